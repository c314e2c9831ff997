#pragma once
/// @file render.hpp
/// Headless rendering of the plant (no GPU, no X server): an EGL surfaceless context on Mesa's
/// software rasteriser (llvmpipe) and MuJoCo's offscreen framebuffer, plus a PNG writer (zlib).
/// Built into the target wheelleg::sim_render only when EGL and zlib were found (docs/sim.md).
/// Not real-time: creating a renderer costs ~0.5 s, a 640 x 480 frame tens of milliseconds.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wheelleg/sim/mujoco_plant.hpp"

namespace wheelleg::sim {

/// An 8-bit RGB image, rows top to bottom.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< 3 * width * height bytes
};

/// Result of a rendering or file call: ok, or what went wrong.
struct RenderResult {
  bool ok = false;
  std::string message;
};

/// Renders frames of one plant's model with the camera `side` of the naming convention (the
/// robot's right side, x forward to the right, z up, tracking the centre of mass).
class OffscreenRenderer {
 public:
  /// Creates the GL context and MuJoCo's render context. width/height are capped by the model's
  /// <visual><global offwidth/offheight> (GenerateMjcf: SimModelOptions::offscreen_*_px); larger
  /// requests are an error. Returns nullptr and sets *error when rendering is not possible here.
  static std::unique_ptr<OffscreenRenderer> Create(const MujocoPlant& plant, int width_px,
                                                   int height_px, std::string* error);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  /// Renders the plant's current state (valid after Reset or Step1) from the side camera.
  RenderResult RenderSideView(const MujocoPlant& plant, Image* image);

  /// "llvmpipe (LLVM ...)" or whatever GL renderer the context got.
  [[nodiscard]] const std::string& gl_renderer() const { return gl_renderer_; }

 private:
  struct State;
  explicit OffscreenRenderer(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
  std::string gl_renderer_;
};

/// Writes an RGB image as a PNG file (8-bit truecolour, zlib-compressed, CRC per chunk).
RenderResult WritePng(const std::string& path, const Image& image);

}  // namespace wheelleg::sim
