#include "modules.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "holoscene C++ core (private: use the public holoscene package)";
  using namespace holoscene::bindings;
  init_core(m);
  init_stereo(m);
  init_grid(m);
  init_registration(m);
  init_sim(m);
  init_detect(m);
  init_context(m);
  init_cloud(m);
  init_rgbd(m);
}
