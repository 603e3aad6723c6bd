#pragma once
// One init_<module>() per binding file; module.cpp calls them all.
#include <pybind11/pybind11.h>

namespace holoscene::bindings {
void init_core(pybind11::module_& m);
void init_stereo(pybind11::module_& m);
void init_grid(pybind11::module_& m);
void init_registration(pybind11::module_& m);
void init_sim(pybind11::module_& m);
void init_detect(pybind11::module_& m);
void init_detect_onnx(pybind11::module_& detect);
void init_detect_hog(pybind11::module_& detect);
void init_detect_bow(pybind11::module_& detect);  // called by init_detect
void init_context(pybind11::module_& m);
void init_context_geometry(pybind11::module_& context);  // called by init_context
void init_cloud(pybind11::module_& m);
void init_rgbd(pybind11::module_& m);
}  // namespace holoscene::bindings
