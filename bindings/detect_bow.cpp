// Bag-of-visual-words crop classifier (holoscene::detect::BowClassifier) in holoscene._core.detect.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cstring>
#include <string>
#include <vector>

#include "array_checks.hpp"
#include "holoscene/detect/bow_classifier.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

using holoscene::detect::BowClassifier;
using holoscene::detect::BowConfig;

// Validated copy of an (H, W) or (H, W, 3) uint8 array into a Mat we own (taken with the GIL held).
cv::Mat image_copy(const py::handle& obj, const std::string& name) {
  if (!py::isinstance<py::array>(obj))
    throw py::value_error(name + " must be a numpy array, got " + std::string(py::str(py::type::handle_of(obj).attr("__name__"))));
  py::array a = py::reinterpret_borrow<py::array>(obj);
  require_image_u8(a, name.c_str());
  const int h = static_cast<int>(a.shape(0)), w = static_cast<int>(a.shape(1));
  cv::Mat m(h, w, a.ndim() == 3 ? CV_8UC3 : CV_8UC1);
  std::memcpy(m.data, a.data(), m.total() * m.elemSize());
  return m;
}

std::vector<cv::Mat> crops_copy(const py::sequence& crops) {
  std::vector<cv::Mat> out;
  out.reserve(py::len(crops));
  for (size_t i = 0; i < py::len(crops); ++i) out.push_back(image_copy(crops[i], "crops[" + std::to_string(i) + "]"));
  return out;
}

py::array_t<double> to_array(const std::vector<double>& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

}  // namespace

void init_detect_bow(py::module_& detect) {
  py::class_<BowConfig>(detect, "BowConfig", "Parameters of BowClassifier (see bow_classifier.hpp).")
      .def(py::init<>())
      .def_readwrite("vocabulary_size", &BowConfig::vocabulary_size)
      .def_readwrite("descriptor", &BowConfig::descriptor)
      .def_readwrite("crop_size", &BowConfig::crop_size)
      .def_readwrite("grid_step", &BowConfig::grid_step)
      .def_readwrite("patch_size", &BowConfig::patch_size)
      .def_readwrite("pyramid_levels", &BowConfig::pyramid_levels)
      .def_readwrite("max_kmeans_descriptors", &BowConfig::max_kmeans_descriptors)
      .def_readwrite("kmeans_iterations", &BowConfig::kmeans_iterations)
      .def_readwrite("kmeans_attempts", &BowConfig::kmeans_attempts)
      .def_readwrite("svm_kernel", &BowConfig::svm_kernel)
      .def_readwrite("svm_c", &BowConfig::svm_c)
      .def_readwrite("svm_gamma", &BowConfig::svm_gamma)
      .def_readwrite("svm_auto", &BowConfig::svm_auto)
      .def_readwrite("score_scale", &BowConfig::score_scale)
      .def_readwrite("seed", &BowConfig::seed)
      .def("validate", &BowConfig::validate, "Raise ValueError naming the first out-of-range field.");

  py::class_<BowClassifier>(detect, "BowClassifier",
                            "Bag-of-visual-words crop classifier: dense SIFT/ORB, k-means vocabulary, SVM.")
      .def_static("train", [](const py::sequence& crops, const py::array& labels, const BowConfig& config) {
        std::vector<cv::Mat> mats = crops_copy(crops);
        require_dtype<int32_t>(labels, "labels");
        require_ndim(labels, "labels", {1}, "(N,)");
        require_c_contiguous(labels, "labels");
        std::vector<int> lab(labels.size());
        std::memcpy(lab.data(), labels.data(), lab.size() * sizeof(int32_t));
        py::gil_scoped_release release;
        return BowClassifier::train(mats, lab, config);
      }, py::arg("crops"), py::arg("labels"), py::arg("config"),
      "Train on uint8 crops (grey or RGB) with int32 labels 0/1 (releases the GIL).")
      .def_static("load", [](const std::string& path) {
        return as_os_error([&] { return BowClassifier::load(path); });
      }, py::arg("path"), "Load a model file (OSError if unreadable, ValueError if not a BoW model).")
      .def("save", [](const BowClassifier& self, const std::string& path) {
        as_os_error([&] { self.save(path); });
      }, py::arg("path"), "Write the model (vocabulary + SVM + config) to one FileStorage YAML file.")
      .def("histograms", [](const BowClassifier& self, const py::sequence& crops) {
        std::vector<cv::Mat> mats = crops_copy(crops);
        cv::Mat h;
        {
          py::gil_scoped_release release;
          h = self.histograms(mats);
        }
        py::array_t<float> out({static_cast<py::ssize_t>(h.rows), static_cast<py::ssize_t>(self.feature_size())});
        if (h.rows) std::memcpy(out.mutable_data(), h.data, h.total() * sizeof(float));
        return out;
      }, py::arg("crops"), "(N, feature_size) float32 normalised word histograms (releases the GIL).")
      .def("decision", [](const BowClassifier& self, const py::sequence& crops) {
        std::vector<cv::Mat> mats = crops_copy(crops);
        std::vector<double> d;
        {
          py::gil_scoped_release release;
          d = self.decision(mats);
        }
        return to_array(d);
      }, py::arg("crops"), "(N,) signed SVM decision values, > 0 = positive (releases the GIL).")
      .def("score", [](const BowClassifier& self, const py::sequence& crops) {
        std::vector<cv::Mat> mats = crops_copy(crops);
        std::vector<double> d;
        {
          py::gil_scoped_release release;
          d = self.score(mats);
        }
        return to_array(d);
      }, py::arg("crops"), "(N,) sigmoid(score_scale * decision) in (0, 1) (releases the GIL).")
      .def("score_boxes", [](const BowClassifier& self, const py::array& image, const py::array& boxes) {
        cv::Mat img = image_copy(image, "image");
        require_points(boxes, "boxes", 4);
        std::vector<cv::Vec4d> b(static_cast<size_t>(boxes.shape(0)));
        if (!b.empty()) std::memcpy(b.data(), boxes.data(), b.size() * sizeof(cv::Vec4d));
        std::vector<double> d;
        {
          py::gil_scoped_release release;
          d = self.score_boxes(img, b);
        }
        return to_array(d);
      }, py::arg("image"), py::arg("boxes"),
      "(N,) scores of (N, 4) float64 boxes [x0, y0, x1, y1] of one uint8 image (releases the GIL).")
      .def_property_readonly("config", &BowClassifier::config)
      .def_property_readonly("vocabulary_size", &BowClassifier::vocabulary_size)
      .def_property_readonly("feature_size", &BowClassifier::feature_size)
      .def_property_readonly("support_vector_count", &BowClassifier::support_vector_count)
      .def_property_readonly("vocabulary", [](const BowClassifier& self) {
        const cv::Mat& v = self.vocabulary();
        py::array_t<float> out({static_cast<py::ssize_t>(v.rows), static_cast<py::ssize_t>(v.cols)});
        for (int r = 0; r < v.rows; ++r) std::memcpy(out.mutable_data(r, 0), v.ptr<float>(r), v.cols * sizeof(float));
        return out;
      }, "(K, D) float32 visual words");
}

}  // namespace holoscene::bindings
