// libFuzzer target: a glTF file through pathkd_anim's loader (which reads files, so
// the input is written to a temporary one), then the animation evaluated at the
// start, middle and end of its first clip. Loaded or refused with pathkd::Error;
// never a crash.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/gltf_loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // .glb when the bytes start with glTF's binary magic, else .gltf (JSON).
  const bool binary =
      size >= 4 && data[0] == 'g' && data[1] == 'l' && data[2] == 'T' && data[3] == 'F';
  static const std::string dir = [] {
    char templ[] = "/tmp/pathkd-fuzz-anim-XXXXXX";
    const char* made = mkdtemp(templ);
    return std::string(made ? made : "/tmp");
  }();
  const std::string path = dir + (binary ? "/input.glb" : "/input.gltf");
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  } else {
    return 0;
  }
  try {
    pathkd::anim::GltfLoadConfig config;
    const pathkd::anim::Model model = pathkd::anim::load_gltf(path, config);
    pathkd::anim::Animator animator(
        model, model.animations.empty() ? std::nullopt : std::optional<uint32_t>(0));
    const double duration = animator.duration();
    for (double t : {0.0, duration / 2, duration}) {
      animator.evaluate(t);
      for (size_t i = 0; i < animator.instance_count(); ++i) {
        if (animator.rigid(i)) {
          (void)animator.transform(i);
        } else {
          (void)animator.positions(i);
        }
      }
    }
  } catch (const pathkd::Error&) {
  }
  return 0;
}
