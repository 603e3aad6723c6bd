#pragma once
// Reading the frame written by make_frame.py (frame.json through cv::FileStorage, which parses plain JSON)
// and writing the results (.npy arrays and one JSON file) so that Python can compare them bit for bit.
#include <cstdint>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace frame_io {

// A required field: a missing one is an error naming it, never a silent default.
inline cv::FileNode need(const cv::FileNode& parent, const std::string& key) {
  const cv::FileNode n = parent[key];
  if (n.empty()) throw std::invalid_argument("frame.json: missing field '" + key + "'");
  return n;
}

inline double number(const cv::FileNode& parent, const std::string& key) {
  return static_cast<double>(need(parent, key));
}

inline std::vector<double> numbers(const cv::FileNode& parent, const std::string& key) {
  std::vector<double> v;
  need(parent, key) >> v;
  return v;
}

// A 3x3 matrix stored row-major as 9 numbers.
inline Eigen::Matrix3d matrix3(const cv::FileNode& parent, const std::string& key) {
  const std::vector<double> v = numbers(parent, key);
  if (v.size() != 9) throw std::invalid_argument("frame.json: '" + key + "' must hold 9 numbers");
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(v.data());
}

// Rows of numbers ([[x0, y0, x1, y1], ...]).
inline std::vector<std::vector<double>> rows(const cv::FileNode& parent, const std::string& key) {
  std::vector<std::vector<double>> out;
  for (const cv::FileNode& row : need(parent, key)) {
    std::vector<double> r;
    row >> r;
    out.push_back(r);
  }
  return out;
}

// NumPy's .npy format (version 1.0): magic, a Python-dict header padded to a multiple of 64 bytes, raw data.
inline void write_npy(const std::string& path, const cv::Mat& m) {
  const char* descr = m.type() == CV_32FC1 ? "<f4" : m.type() == CV_64FC1 ? "<f8" : nullptr;
  if (!descr || !m.isContinuous()) throw std::invalid_argument("write_npy: needs a continuous CV_32F or CV_64F matrix");
  std::string header = std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': (" +
                       std::to_string(m.rows) + ", " + std::to_string(m.cols) + "), }";
  header.append(63 - (10 + header.size()) % 64, ' ');
  header += '\n';
  std::ofstream f(path, std::ios::binary);
  const std::uint16_t len = static_cast<std::uint16_t>(header.size());  // little-endian hosts (x86, aarch64)
  f.write("\x93NUMPY\x01\x00", 8);
  f.write(reinterpret_cast<const char*>(&len), 2);
  f << header;
  f.write(reinterpret_cast<const char*>(m.data), static_cast<std::streamsize>(m.total() * m.elemSize()));
  if (!f) throw std::runtime_error("cannot write " + path);
}

// JSON text of numbers with 17 significant digits (they read back as the same doubles).
inline std::string json_number(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

// A JSON string (the names written here hold no quotes or backslashes).
inline std::string json_string(const std::string& s) { return "\"" + s + "\""; }

// [to_json(item), ...]
template <class Seq, class F>
std::string json_array(const Seq& items, F to_json) {
  std::string s;
  for (const auto& x : items) s += (s.empty() ? "" : ", ") + to_json(x);
  return "[" + s + "]";
}

template <class Seq>
std::string json_list(const Seq& numbers) {
  return json_array(numbers, [](const auto& v) { return json_number(static_cast<double>(v)); });
}

// A JSON object built field by field: JsonObject().add("key", json_text).str().
class JsonObject {
 public:
  JsonObject& add(const std::string& key, const std::string& json) {
    text_ += (text_.empty() ? "{" : ", ") + json_string(key) + ": " + json;
    return *this;
  }
  std::string str() const { return text_.empty() ? "{}" : text_ + "}"; }

 private:
  std::string text_;
};

}  // namespace frame_io
