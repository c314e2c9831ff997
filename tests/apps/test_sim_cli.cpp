// `wheelleg sim` and `wheelleg sim compare` as the user runs them: the outputs of a run (cycle
// log, CSVs, plots, a filmstrip rendered headless that is not blank), the --json summary keys,
// progress lines only without --json, and clear errors (exit code, JSON error object) for bad
// flags and files.
#include <gtest/gtest.h>
#include <png.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_runner.hpp"

namespace wheelleg {
namespace {

namespace fs = std::filesystem;
using testing::RunCli;

std::string TempDir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("wheelleg_sim_cli_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

struct Rgb {
  int width = 0, height = 0;
  std::vector<unsigned char> px;
};

bool DecodePng(const std::string& path, Rgb* out) {  // libpng: independent of our encoder
  png_image image;
  std::memset(&image, 0, sizeof(image));
  image.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_file(&image, path.c_str()) == 0) return false;
  image.format = PNG_FORMAT_RGB;
  out->width = static_cast<int>(image.width);
  out->height = static_cast<int>(image.height);
  out->px.resize(PNG_IMAGE_SIZE(image));
  return png_image_finish_read(&image, nullptr, out->px.data(), 0, nullptr) != 0;
}

/// Variance of the grey level of the pixels in columns [x0, x1).
double Variance(const Rgb& im, int x0, int x1) {
  double s = 0.0, s2 = 0.0, n = 0.0;
  for (int y = 0; y < im.height; ++y) {
    for (int x = x0; x < x1; ++x) {
      const unsigned char* p = &im.px[static_cast<std::size_t>(3 * (y * im.width + x))];
      const double g = (p[0] + p[1] + p[2]) / 3.0;
      s += g;
      s2 += g * g;
      n += 1.0;
    }
  }
  return s2 / n - (s / n) * (s / n);
}

TEST(SimCli, StandUpRunWritesLogPlotsAndANonBlankFilmstrip) {
  const std::string out = TempDir("stand_up");
  const auto r = RunCli(
      "sim --robot config/dm_balance.yaml --scenario stand_up --frames 3 "
      "--no-video --json --out " +
      out);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(r.err.find("real time"), std::string::npos) << r.err;  // no progress with --json
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"scenario", "success", "max_abs_pitch_rad", "settle_time_s", "fallbacks",
                          "overruns", "loop_closure_max_m", "sim_realtime_factor", "criteria"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["scenario"], "stand_up");
  EXPECT_EQ(j["success"], true);
  EXPECT_LT(j["loop_closure_max_m"].get<double>(), 0.001);
  EXPECT_GT(j["sim_realtime_factor"].get<double>(), 0.0);
  const fs::path dir = fs::path(out) / "stand_up";
  for (const char* f : {"cycle.wlog", "cycle.csv", "truth.csv", "summary.json", "pitch.png",
                        "legs.png", "motion.png", "torques.png", "mode.png", "filmstrip.png"}) {
    EXPECT_TRUE(fs::is_regular_file(dir / f)) << f;
  }
  EXPECT_FALSE(fs::exists(dir / "mpc.png"));  // an LQR run has no solve times
  // The runtime's log as CSV: a record per CAN cycle after the 50 ms bring-up, 500 Hz.
  std::ifstream csv(dir / "cycle.csv");
  std::string line;
  int rows = -1;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, j["cycles"].get<int>());
  EXPECT_EQ(rows, static_cast<int>(std::lround((6.0 - 0.05) * 500)));

  // Filmstrip: 3 frames of 320 x 240 side by side with 4 px gaps; each frame has pixel variance
  // (not a black or empty buffer), and the first (sitting) differs from the last (standing).
  Rgb strip;
  ASSERT_TRUE(DecodePng((dir / "filmstrip.png").string(), &strip));
  EXPECT_EQ(strip.width, 3 * 320 + 2 * 4);
  EXPECT_EQ(strip.height, 240);
  for (int k = 0; k < 3; ++k) EXPECT_GT(Variance(strip, k * 324, k * 324 + 320), 100.0) << k;
  double diff = 0.0;
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320 * 3; ++x) {
      diff += std::abs(strip.px[static_cast<std::size_t>(3 * (y * strip.width) + x)] -
                       strip.px[static_cast<std::size_t>(3 * (y * strip.width + 648) + x)]);
    }
  }
  EXPECT_GT(diff / (240.0 * 960.0), 1.0);
  const auto times = j["outputs"]["filmstrip_times_s"];
  ASSERT_EQ(times.size(), 3U);
  EXPECT_NEAR(times[1].get<double>(), 2.0, 0.002);  // every duration / frames = 2 s
  EXPECT_TRUE(j["notes"].dump().find("video off") != std::string::npos) << j["notes"];
}

// The MP4 (ffmpeg is one of scripts/wheelleg's packages): decoded by ffprobe, independent of the
// encoder pipe: h264, 320 x 240, 25 frames per simulated second (balance runs 5 s from t = 0).
// Without ffmpeg on PATH the run says so and writes no video.
TEST(SimCli, VideoIsAnMp4OfTheWholeRunWhenFfmpegIsOnPath) {
  const std::string out = TempDir("video");
  const auto r = RunCli(
      "sim --robot config/dm_balance.yaml --scenario balance --frames 0 --no-plots --json --out " +
      out);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const fs::path video = fs::path(out) / "balance" / "video.mp4";
  if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0) {
    EXPECT_FALSE(fs::exists(video));
    EXPECT_NE(j["notes"].dump().find("ffmpeg not on PATH"), std::string::npos) << j["notes"];
    return;
  }
  ASSERT_TRUE(fs::is_regular_file(video)) << j["notes"];
  EXPECT_EQ(j["outputs"]["video"], video.string());
  const fs::path probe = fs::path(out) / "probe.txt";
  ASSERT_EQ(std::system(("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                         "stream=codec_name,width,height,nb_read_frames -of csv=p=0 \"" +
                         video.string() + "\" > \"" + probe.string() + "\"")
                            .c_str()),
            0);
  std::ifstream in(probe);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "h264,320,240,125");
}

TEST(SimCli, ProgressLinesOnStderrWithoutJson) {
  const std::string out = TempDir("progress");
  const auto r = RunCli(
      "sim --robot config/rm_infantry.yaml --scenario balance --frames 0 "
      "--no-plots --no-video --out " +
      out);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  // balance runs 5 s: a line at t = 1, 2, 3, 4 s.
  int lines = 0;
  for (std::size_t p = r.err.find("real time"); p != std::string::npos;
       p = r.err.find("real time", p + 1)) {
    ++lines;
  }
  EXPECT_EQ(lines, 4) << r.err;
  EXPECT_NE(r.out.find("balance (rm_infantry, lqr): PASS"), std::string::npos) << r.out;
}

TEST(SimCli, BadFlagsAndFilesAreClearErrorsWithAJsonErrorObject) {
  const std::string dir = TempDir("errors");
  const std::string bad = dir + "/bad.yaml";
  std::ofstream(bad) << "duration_s: 1\nsucess: {}\n";
  struct Case {
    std::string args;
    int code;
    std::string kind, needle;
  };
  const Case cases[] = {
      {"sim --scenario balance", 2, "usage", "--robot"},
      {"sim --robot config/dm_balance.yaml", 2, "usage", "--scenario"},
      {"sim --robot config/dm_balance.yaml --scenario balanse", 1, "config", "push_recovery"},
      {"sim --robot config/dm_balance.yaml --scenario " + bad, 1, "config", "sucess"},
      {"sim --robot config/dm_balance.yaml --scenario balance --controller pid", 2, "usage",
       "--controller"},
      {"sim --robot config/dm_balance.yaml --scenario balance --model nope.xml", 2, "usage",
       "nope.xml"},
      {"sim --robot config/dm_balance.yaml --scenario balance --frames 99", 2, "usage", "--frames"},
      {"sim --robot config/nope.yaml --scenario balance", 1, "config", "nope.yaml"},
      {"sim compare --robot config/dm_balance.yaml --scenario balance,bump", 2, "usage",
       "one scenario"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.args);
    const auto r = RunCli(c.args + " --out " + dir + " --json");
    EXPECT_EQ(r.exit_code, c.code) << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_TRUE(j.contains("error")) << r.out;
    EXPECT_EQ(j["error"]["kind"], c.kind);
    EXPECT_EQ(j["error"]["exit_code"], c.code);
    EXPECT_NE(j["error"]["message"].get<std::string>().find(c.needle), std::string::npos);
  }
  // A scenario that misses its criteria: exit 1, the summary with success false and the error.
  const std::string strict = dir + "/strict.yaml";
  std::ofstream(strict) << "duration_s: 1\ncommands: {s: {at_s: 0, request: stand_up}}\n"
                           "success: {max_abs_pitch_rad: 0.001}\nstart: {pitch_rad: 0.05}\n";
  const auto r = RunCli("sim --robot config/dm_balance.yaml --scenario " + strict +
                        " --frames 0 --no-plots --json --out " + dir);
  EXPECT_EQ(r.exit_code, 1);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["success"], false);
  EXPECT_NE(j["failure"].get<std::string>().find("max_abs_pitch_rad"), std::string::npos);
  EXPECT_EQ(j["error"]["kind"], "runtime");
}

TEST(SimCli, CompareRunsBothLawsAndWritesTheOverlay) {
  const std::string dir = TempDir("compare");
  const std::string sc = dir + "/short_push.yaml";
  std::ofstream(sc) << "description: a short push\nduration_s: 3\n"
                       "commands: {s: {at_s: 0, request: stand_up}}\n"
                       "pushes: {p: {at_s: 1.0, speed_change_mps: 0.1}}\n"
                       "success: {final_mode: balance}\n";
  const auto r = RunCli("sim compare --robot config/dm_balance.yaml --scenario " + sc +
                        " --json --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["lqr"]["controller"], "lqr");
  EXPECT_EQ(j["mpc"]["controller"], "mpc");
  EXPECT_EQ(j["lqr"]["mpc"]["solves"], 0);
  EXPECT_GT(j["mpc"]["mpc"]["solves"].get<int>(), 0);
  // 0.1 m/s on 2.085 kg = 0.2085 N*s, recovered by both.
  EXPECT_NEAR(j["lqr"]["largest_push_recovered_ns"].get<double>(), 0.2085, 1e-9);
  EXPECT_NEAR(j["mpc"]["largest_push_recovered_ns"].get<double>(), 0.2085, 1e-9);
  EXPECT_TRUE(fs::is_regular_file(j["plot"].get<std::string>()));
  const auto text =
      RunCli("sim compare --robot config/dm_balance.yaml --scenario " + sc + " --out " + dir);
  EXPECT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("largest push recovered [N*s]"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("fallbacks"), std::string::npos) << text.out;
}

}  // namespace
}  // namespace wheelleg
