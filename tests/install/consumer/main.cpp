// One triangle, one ray straight down onto it: exit status 0 when it hits at t = 1.
#include <cstdio>

#include "pathkd/engine.hpp"

int main() {
  pathkd::Engine engine;
  pathkd::Scene scene(engine, {pathkd::MeshData{{0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 1, 2}}});
  const pathkd::Ray ray{{0.25f, 0.25f, 1}, 0, {0, 0, -1}, 10};
  const pathkd::Hit hit = scene.build()->trace({&ray, 1}, pathkd::TraceMode::kClosest)[0];
  std::printf("prim %u t %g on %s\n", hit.prim, hit.t, engine.device().name.c_str());
  return hit.prim == 0 && hit.t == 1.0f ? 0 : 1;
}
