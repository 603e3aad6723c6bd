// holoscene._core.detect: the ONNX (YOLOv5 / YOLOv8 through OpenCV DNN) detector and its decode step.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cstring>

#include "array_checks.hpp"
#include "holoscene/detect/onnx_detector.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

using namespace holoscene::detect;

// Validated copy of an (H, W) or (H, W, 3) uint8 array (taken with the GIL held).
cv::Mat image_copy(const py::array& image) {
  require_image_u8(image, "image");
  const int h = static_cast<int>(image.shape(0)), w = static_cast<int>(image.shape(1));
  cv::Mat m(h, w, image.ndim() == 3 ? CV_8UC3 : CV_8UC1);
  std::memcpy(m.data, image.data(), static_cast<size_t>(image.nbytes()));
  return m;
}

// A (1, A, B) float32 C-contiguous array as a 3-D Mat sharing its memory.
cv::Mat output_view(const py::array& output) {
  require_dtype<float>(output, "output");
  require_ndim(output, "output", {3}, "(1, N, 5 + nc) (YOLOv5) or (1, 4 + nc, N) (YOLOv8)");
  require_nonempty(output, "output");
  require_c_contiguous(output, "output");
  int sizes[3] = {static_cast<int>(output.shape(0)), static_cast<int>(output.shape(1)),
                  static_cast<int>(output.shape(2))};
  return cv::Mat(3, sizes, CV_32F, const_cast<void*>(output.data()));
}

py::array_t<float> mat_to_array(const cv::Mat& m) {
  std::vector<py::ssize_t> shape;
  for (int i = 0; i < m.dims; ++i) shape.push_back(m.size[i]);
  py::array_t<float> out(shape);
  cv::Mat c = m.isContinuous() ? m : m.clone();
  std::memcpy(out.mutable_data(), c.ptr<float>(), c.total() * sizeof(float));
  return out;
}

YoloLayout layout_arg(const std::string& s) { return parse_yolo_layout(s); }

}  // namespace

void init_detect_onnx(py::module_& detect) {
  py::class_<Letterbox>(detect, "Letterbox", "Geometry of a letterbox (aspect kept, centred, pad 114).")
      .def_readonly("src_width", &Letterbox::src_width)
      .def_readonly("src_height", &Letterbox::src_height)
      .def_readonly("input_size", &Letterbox::input_size)
      .def_readonly("scale", &Letterbox::scale)
      .def_readonly("resized_width", &Letterbox::resized_width)
      .def_readonly("resized_height", &Letterbox::resized_height)
      .def_readonly("pad_x", &Letterbox::pad_x)
      .def_readonly("pad_y", &Letterbox::pad_y);

  detect.def("make_letterbox", &make_letterbox, py::arg("src_width"), py::arg("src_height"), py::arg("input_size"),
             "Letterbox of a src_width x src_height image into an input_size square.");

  detect.def("apply_letterbox", [](py::array image, const Letterbox& lb) {
    require_image_u8(image, "image");
    if (image.ndim() != 3) throw py::value_error("image must have shape (H, W, 3), got " + shape_str(image));
    cv::Mat m = image_copy(image), out;
    {
      py::gil_scoped_release release;
      out = apply_letterbox(m, lb);
    }
    py::array_t<uint8_t> a({out.rows, out.cols, 3});
    std::memcpy(a.mutable_data(), out.data, static_cast<size_t>(out.total() * 3));
    return a;
  }, py::arg("image"), py::arg("letterbox"), "The letterboxed (S, S, 3) uint8 image.");

  detect.def("decode_yolo", [](py::array output, const Letterbox& lb, float conf, float iou,
                               const std::string& layout) {
    cv::Mat out = output_view(output);
    YoloDecodeParams p{conf, iou, layout_arg(layout)};
    std::vector<YoloDetection> dets;
    {
      py::gil_scoped_release release;
      dets = decode_yolo(out, lb, p);
    }
    py::list r;
    for (const auto& d : dets) r.append(py::make_tuple(d.class_id, d.score, py::make_tuple(d.x0, d.y0, d.x1, d.y1)));
    return r;
  }, py::arg("output"), py::arg("letterbox"), py::arg("conf"), py::arg("iou"), py::arg("layout"),
  "Decode a raw (1, A, B) float32 detector output: list of (class_id, score, (x0, y0, x1, y1)).");

  detect.def("yolo_output_info", [](py::array output, const std::string& layout) {
    YoloOutputInfo i = yolo_output_info(output_view(output), layout_arg(layout));
    return py::make_tuple(to_string(i.layout), i.num_candidates, i.num_classes);
  }, py::arg("output"), py::arg("layout"), "(layout, num_candidates, num_classes) of a detector output.");

  py::class_<ONNXDetectorConfig>(detect, "ONNXDetectorConfig")
      .def(py::init<>())
      .def_readwrite("input_size", &ONNXDetectorConfig::input_size)
      .def_readwrite("conf", &ONNXDetectorConfig::conf)
      .def_readwrite("iou", &ONNXDetectorConfig::iou)
      .def_property("layout", [](const ONNXDetectorConfig& c) { return to_string(c.layout); },
                    [](ONNXDetectorConfig& c, const std::string& s) { c.layout = layout_arg(s); })
      .def("validate", &ONNXDetectorConfig::validate);

  py::class_<ONNXDetector>(detect, "ONNXDetector")
      .def(py::init([](const std::string& path, const ONNXDetectorConfig& config) {
             return as_os_error([&] {
               py::gil_scoped_release release;
               return std::make_unique<ONNXDetector>(path, config);
             });
           }),
           py::arg("model_path"), py::arg("config"))
      .def("detect", [](const ONNXDetector& self, py::array image) {
        cv::Mat m = image_copy(image);
        std::vector<YoloDetection> dets;
        {
          py::gil_scoped_release release;
          dets = self.detect(m);
        }
        py::list r;
        for (const auto& d : dets)
          r.append(py::make_tuple(d.class_id, d.score, py::make_tuple(d.x0, d.y0, d.x1, d.y1)));
        return r;
      }, py::arg("image"), "Detect in an (H, W, 3) RGB or (H, W) grey uint8 image: list of (class_id, score, box).")
      .def("forward", [](const ONNXDetector& self, py::array image) {
        cv::Mat m = image_copy(image), out;
        Letterbox lb;
        {
          py::gil_scoped_release release;
          out = self.forward(m, &lb);
        }
        return py::make_tuple(mat_to_array(out), lb);
      }, py::arg("image"), "(raw output, letterbox) of one forward pass.")
      .def_property_readonly("model_path", &ONNXDetector::model_path)
      .def_property_readonly("layout", [](const ONNXDetector& s) { return to_string(s.output_info().layout); })
      .def_property_readonly("num_candidates", [](const ONNXDetector& s) { return s.output_info().num_candidates; })
      .def_property_readonly("num_classes", [](const ONNXDetector& s) { return s.output_info().num_classes; });
}

}  // namespace holoscene::bindings
