// Headless rendering of the plant (issue 10, item 4): a side view that is not blank, shows the
// robot, changes with the pose, and survives the PNG round trip through an independent decoder
// (libpng).
#include <gtest/gtest.h>
#include <png.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "wheelleg/sim/render.hpp"

namespace wheelleg::sim {
namespace {

double Variance(const Image& im) {
  double sum = 0.0, sum2 = 0.0;
  for (std::uint8_t v : im.rgb) {
    sum += v;
    sum2 += static_cast<double>(v) * v;
  }
  const double n = static_cast<double>(im.rgb.size());
  return sum2 / n - (sum / n) * (sum / n);
}

/// Pixels of the body's orange (rgba 0.8 0.5 0.2 in the generated model) under any lighting:
/// red clearly above green clearly above blue.
int OrangePixels(const Image& im) {
  int n = 0;
  for (std::size_t i = 0; i + 2 < im.rgb.size(); i += 3) {
    const int r = im.rgb[i], g = im.rgb[i + 1], b = im.rgb[i + 2];
    if (r > 60 && r > g + 25 && g > b + 25) ++n;
  }
  return n;
}

bool DecodeWithLibpng(const std::string& path, Image* out) {
  png_image image;
  std::memset(&image, 0, sizeof(image));
  image.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_file(&image, path.c_str()) == 0) return false;
  image.format = PNG_FORMAT_RGB;
  out->width = static_cast<int>(image.width);
  out->height = static_cast<int>(image.height);
  out->rgb.resize(PNG_IMAGE_SIZE(image));
  return png_image_finish_read(&image, nullptr, out->rgb.data(), 0, nullptr) != 0;
}

TEST(SimRender, SideViewShowsTheRobotAndRoundTripsThroughPng) {
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/rm_infantry.yaml");
  MujocoPlant plant = MujocoPlant::Generated(robot);
  std::string error;
  std::unique_ptr<OffscreenRenderer> renderer = OffscreenRenderer::Create(plant, 320, 240, &error);
  ASSERT_NE(renderer, nullptr) << error;
  std::printf("[ sim ] GL renderer: %s\n", renderer->gl_renderer().c_str());
  ASSERT_EQ(plant.Reset(NamedPose::kStanding), SimStatus::kOk);
  Image standing, sitting;
  RenderResult r = renderer->RenderSideView(plant, &standing);
  ASSERT_TRUE(r.ok) << r.message;
  ASSERT_EQ(standing.width, 320);
  ASSERT_EQ(standing.rgb.size(), 3u * 320u * 240u);
  // Not blank (a failed context gives one flat colour: variance 0) and the robot is in view.
  EXPECT_GT(Variance(standing), 100.0);
  EXPECT_GT(OrangePixels(standing), 200);
  // A different pose gives a different picture.
  ASSERT_EQ(plant.Reset(InitialPose{robot.dynamics.leg_length_max_m, 0.3, 0.2}), SimStatus::kOk);
  r = renderer->RenderSideView(plant, &sitting);
  ASSERT_TRUE(r.ok) << r.message;
  int changed = 0;
  for (std::size_t i = 0; i < standing.rgb.size(); ++i)
    changed += standing.rgb[i] != sitting.rgb[i];
  EXPECT_GT(changed, 1000);
  // PNG written by our encoder, read back by libpng: the same pixels.
  const std::string path =
      (std::filesystem::temp_directory_path() / "wheelleg_test_sim_render.png").string();
  r = WritePng(path, standing);
  ASSERT_TRUE(r.ok) << r.message;
  Image decoded;
  ASSERT_TRUE(DecodeWithLibpng(path, &decoded));
  if (std::getenv("WHEELLEG_KEEP_RENDER") == nullptr) std::filesystem::remove(path);
  EXPECT_EQ(decoded.width, standing.width);
  EXPECT_EQ(decoded.height, standing.height);
  EXPECT_TRUE(decoded.rgb == standing.rgb);
}

TEST(SimRender, BadRequestsAreErrors) {
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/dm_balance.yaml");
  MujocoPlant plant = MujocoPlant::Generated(robot);
  std::string error;
  EXPECT_EQ(OffscreenRenderer::Create(plant, 4000, 240, &error), nullptr);
  EXPECT_EQ(error,
            "OffscreenRenderer: size 4000 x 240 outside the model's offscreen buffer 640 x 480");
  Image bad;
  bad.width = 2;
  bad.height = 2;
  bad.rgb.resize(5);
  const RenderResult r = WritePng("/tmp/x.png", bad);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.message, "WritePng: image size 2 x 2 does not match its 5 bytes");
  Image ok;
  ok.width = 1;
  ok.height = 1;
  ok.rgb = {1, 2, 3};
  EXPECT_EQ(WritePng("/nonexistent/dir/x.png", ok).message,
            "WritePng: cannot open '/nonexistent/dir/x.png' for writing");
}

}  // namespace
}  // namespace wheelleg::sim
