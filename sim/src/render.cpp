// Offscreen rendering through EGL surfaceless + Mesa llvmpipe (shared/reference/mujoco-notes.md
// section 6.2): pbuffer-capable config, desktop OpenGL API (MuJoCo 2.2.2 uses fixed-function GL),
// no surface; MuJoCo renders into its own offscreen framebuffer.
#include "wheelleg/sim/render.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <mujoco/mujoco.h>

#include <cstring>

namespace wheelleg::sim {

struct OffscreenRenderer::State {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  const mjModel* model = nullptr;
  mjData* data = nullptr;  // a copy of the plant's state (mjv_updateScene wants it mutable)
  mjvScene scene;
  mjvCamera camera;
  mjvOption option;
  mjrContext render;
  bool scene_made = false;
  bool render_made = false;
  int width = 0, height = 0;
  std::vector<unsigned char> pixels;

  ~State() {
    if (display != EGL_NO_DISPLAY && context != EGL_NO_CONTEXT) {
      eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context);
    }
    if (render_made) mjr_freeContext(&render);
    if (scene_made) mjv_freeScene(&scene);
    if (data != nullptr) mj_deleteData(data);
    if (display != EGL_NO_DISPLAY) {
      eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      if (context != EGL_NO_CONTEXT) eglDestroyContext(display, context);
      eglTerminate(display);
    }
  }
};

OffscreenRenderer::OffscreenRenderer(std::unique_ptr<State> state) : state_(std::move(state)) {}
OffscreenRenderer::~OffscreenRenderer() = default;

std::unique_ptr<OffscreenRenderer> OffscreenRenderer::Create(const MujocoPlant& plant, int width_px,
                                                             int height_px, std::string* error) {
  auto fail = [&](const std::string& what) {
    if (error != nullptr) *error = "OffscreenRenderer: " + what;
    return nullptr;
  };
  const mjModel* m = plant.model();
  if (width_px <= 0 || height_px <= 0 || width_px > m->vis.global.offwidth ||
      height_px > m->vis.global.offheight) {
    return fail("size " + std::to_string(width_px) + " x " + std::to_string(height_px) +
                " outside the model's offscreen buffer " + std::to_string(m->vis.global.offwidth) +
                " x " + std::to_string(m->vis.global.offheight));
  }
  const int camera = mj_name2id(m, mjOBJ_CAMERA, "side");
  if (camera < 0) return fail("the model has no camera 'side'");
  auto state = std::make_unique<State>();
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display == nullptr) return fail("EGL has no eglGetPlatformDisplayEXT");
  state->display =
      get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (state->display == EGL_NO_DISPLAY) return fail("no EGL surfaceless display (Mesa)");
  EGLint major = 0, minor = 0;
  if (eglInitialize(state->display, &major, &minor) != EGL_TRUE) {
    state->display = EGL_NO_DISPLAY;
    return fail("eglInitialize failed");
  }
  const EGLint config_attributes[] = {EGL_SURFACE_TYPE,
                                      EGL_PBUFFER_BIT,
                                      EGL_RED_SIZE,
                                      8,
                                      EGL_GREEN_SIZE,
                                      8,
                                      EGL_BLUE_SIZE,
                                      8,
                                      EGL_ALPHA_SIZE,
                                      8,
                                      EGL_DEPTH_SIZE,
                                      24,
                                      EGL_STENCIL_SIZE,
                                      8,
                                      EGL_RENDERABLE_TYPE,
                                      EGL_OPENGL_BIT,
                                      EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  if (eglChooseConfig(state->display, config_attributes, &config, 1, &configs) != EGL_TRUE ||
      configs < 1) {
    return fail("no EGL config with a pbuffer, RGBA8, depth 24, stencil 8 and desktop OpenGL");
  }
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) return fail("eglBindAPI(EGL_OPENGL_API) failed");
  state->context = eglCreateContext(state->display, config, EGL_NO_CONTEXT, nullptr);
  if (state->context == EGL_NO_CONTEXT) return fail("eglCreateContext failed");
  if (eglMakeCurrent(state->display, EGL_NO_SURFACE, EGL_NO_SURFACE, state->context) != EGL_TRUE) {
    return fail("eglMakeCurrent (surfaceless) failed");
  }
  // glGetString through EGL: no libGL (GLX) in the process, one GL provider (mujoco-notes 6).
  constexpr unsigned int kGlRenderer = 0x1F01;  // GL_RENDERER (no GL header needed)
  using GetString = const unsigned char* (*)(unsigned int);
  auto get_string = reinterpret_cast<GetString>(eglGetProcAddress("glGetString"));
  if (get_string == nullptr) return fail("EGL does not provide glGetString");
  const auto* gl_renderer = reinterpret_cast<const char*>(get_string(kGlRenderer));
  if (gl_renderer == nullptr) return fail("the GL context does not answer glGetString");
  state->model = m;
  state->data = mj_makeData(m);
  mjv_defaultScene(&state->scene);
  mjv_defaultCamera(&state->camera);
  mjv_defaultOption(&state->option);
  mjr_defaultContext(&state->render);
  mjv_makeScene(m, &state->scene, 2000);
  state->scene_made = true;
  mjr_makeContext(m, &state->render, mjFONTSCALE_100);
  state->render_made = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &state->render);
  if (state->render.currentBuffer != mjFB_OFFSCREEN) {
    return fail("MuJoCo could not select its offscreen framebuffer");
  }
  state->camera.type = mjCAMERA_FIXED;
  state->camera.fixedcamid = camera;
  state->width = width_px;
  state->height = height_px;
  state->pixels.resize(3 * static_cast<std::size_t>(width_px) *
                       static_cast<std::size_t>(height_px));
  std::unique_ptr<OffscreenRenderer> r(new OffscreenRenderer(std::move(state)));
  r->gl_renderer_ = gl_renderer;
  return r;
}

RenderResult OffscreenRenderer::RenderSideView(const MujocoPlant& plant, Image* image) {
  State& s = *state_;
  if (plant.model() != s.model) return {false, "RenderSideView: a different plant's model"};
  if (eglMakeCurrent(s.display, EGL_NO_SURFACE, EGL_NO_SURFACE, s.context) != EGL_TRUE) {
    return {false, "RenderSideView: eglMakeCurrent failed"};
  }
  mj_copyData(s.data, s.model, plant.data());
  mjv_updateScene(s.model, s.data, &s.option, nullptr, &s.camera, mjCAT_ALL, &s.scene);
  const mjrRect viewport = {0, 0, s.width, s.height};
  mjr_render(viewport, &s.scene, &s.render);
  mjr_finish();
  mjr_readPixels(s.pixels.data(), nullptr, viewport, &s.render);
  // MuJoCo returns the rows bottom-up.
  image->width = s.width;
  image->height = s.height;
  image->rgb.resize(s.pixels.size());
  const std::size_t row = 3 * static_cast<std::size_t>(s.width);
  for (int y = 0; y < s.height; ++y) {
    std::memcpy(image->rgb.data() + row * static_cast<std::size_t>(y),
                s.pixels.data() + row * static_cast<std::size_t>(s.height - 1 - y), row);
  }
  return {true, ""};
}

}  // namespace wheelleg::sim
