#include "core/yaml.h"

#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <sstream>

#include "core/check.h"

namespace tp {

std::string ReadTextFile(const std::string& path) {
  TP_THROW_UNLESS(std::filesystem::exists(path), path << ": file not found");
  std::ifstream in(path, std::ios::binary);
  TP_THROW_UNLESS(in.good(), path << ": cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  TP_THROW_UNLESS(!in.bad(), path << ": read error");
  return ss.str();
}

void WriteTextFile(const std::string& path, const std::string& text) {
  const std::filesystem::path p(path);
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    TP_THROW_UNLESS(out.good(), path << ": cannot open for writing");
    out << text;
    out.flush();
    TP_THROW_UNLESS(out.good(), path << ": write error");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  TP_THROW_UNLESS(!ec, path << ": cannot rename temporary file: " << ec.message());
}

YamlReader::YamlReader(const std::string& path) : path_(path) { Open(ReadTextFile(path)); }

YamlReader YamlReader::FromString(const std::string& text, const std::string& name) {
  YamlReader r;
  r.path_ = name;
  r.Open(text);
  return r;
}

void YamlReader::Open(const std::string& text) {
  std::string body = text;
  // Drop a standard "%YAML 1.x" directive, then add the one FileStorage wants.
  if (body.rfind("%YAML:", 0) != 0) {
    if (body.rfind("%YAML", 0) == 0) body = body.substr(body.find('\n') + 1);
    body = "%YAML:1.0\n" + body;
  }
  try {
    fs_.open(body, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    TP_THROW(path_ << ": not valid YAML: " << e.err);
  } catch (const std::exception& e) {
    // OpenCV 4.6's YAML parser throws std::length_error (not cv::Exception) for an empty key in
    // a nested map ("a:\n  b: 1\n  : x"), found by issue 17's fuzzers.
    TP_THROW(path_ << ": not valid YAML (" << e.what() << ")");
  }
  TP_THROW_UNLESS(fs_.isOpened(), path_ << ": not valid YAML");
}

std::string YamlNode::Location() const { return where.empty() ? file : file + ": " + where; }

bool YamlNode::Has(const std::string& key) const {
  return node.isMap() && !node[key].empty() && !node[key].isNone();
}

YamlNode YamlNode::operator[](const std::string& key) const {
  return {node.isMap() ? node[key] : cv::FileNode(), file, where.empty() ? key : where + "." + key};
}

YamlNode YamlNode::At(int index) const {
  TP_THROW_UNLESS(node.isSeq() && index >= 0 && index < static_cast<int>(node.size()),
                  Location() << ": no element " << index);
  return {node[index], file, where + "[" + std::to_string(index) + "]"};
}

YamlNode YamlNode::Required(const std::string& key) const {
  TP_THROW_UNLESS(node.isMap(), Location() << ": expected a map containing field '" << key << "'");
  YamlNode child = (*this)[key];
  TP_THROW_UNLESS(!child.node.empty() && !child.node.isNone(),
                  file << ": missing field '" << child.where << "'");
  return child;
}

int YamlNode::size() const {
  if (node.empty() || node.isNone()) return 0;
  return static_cast<int>(node.size());
}

double YamlNode::AsDouble() const {
  TP_THROW_UNLESS(node.isReal() || node.isInt(), Location() << ": expected a number");
  return static_cast<double>(node);
}

int YamlNode::AsInt() const {
  if (node.isReal()) {
    const double v = static_cast<double>(node);
    // Range first: casting a double outside int's range (e.g. 6.7e87, found by issue 17's fuzzer)
    // is undefined behaviour.
    TP_THROW_UNLESS(v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max() &&
                        v == static_cast<double>(static_cast<int>(v)),
                    Location() << ": expected an integer, got " << v);
    return static_cast<int>(v);
  }
  TP_THROW_UNLESS(node.isInt(), Location() << ": expected an integer");
  return static_cast<int>(node);
}

std::string YamlNode::AsString() const {
  TP_THROW_UNLESS(node.isString(), Location() << ": expected a string");
  return static_cast<std::string>(node);
}

bool YamlNode::AsBool() const {
  if (node.isInt()) return static_cast<int>(node) != 0;
  TP_THROW_UNLESS(node.isString(), Location() << ": expected true or false");
  const std::string s = static_cast<std::string>(node);
  if (s == "true" || s == "True" || s == "yes") return true;
  if (s == "false" || s == "False" || s == "no") return false;
  TP_THROW(Location() << ": expected true or false, got '" << s << "'");
}

std::vector<double> YamlNode::AsDoubles() const {
  TP_THROW_UNLESS(node.isSeq(), Location() << ": expected a list of numbers");
  std::vector<double> out;
  out.reserve(node.size());
  for (int i = 0; i < static_cast<int>(node.size()); ++i) out.push_back(At(i).AsDouble());
  return out;
}

std::vector<std::string> YamlNode::AsStrings() const {
  TP_THROW_UNLESS(node.isSeq(), Location() << ": expected a list of strings");
  std::vector<std::string> out;
  out.reserve(node.size());
  for (int i = 0; i < static_cast<int>(node.size()); ++i) out.push_back(At(i).AsString());
  return out;
}

Eigen::MatrixXd YamlNode::AsMatrix(int rows, int cols) const {
  TP_THROW_UNLESS(!node.empty() && !node.isNone(), file << ": missing field '" << where << "'");
  Eigen::MatrixXd m(rows, cols);
  if (node.isMap() && !node["data"].empty() && node["rows"].empty() && node["dt"].empty()) {
    TP_THROW(Location() << ": matrix map needs 'rows', 'cols' and 'data'");
  }
  if (node.isMap() && !node["dt"].empty()) {  // !!opencv-matrix
    cv::Mat mat;
    try {
      node >> mat;
    } catch (const cv::Exception& e) {
      TP_THROW(Location() << ": malformed matrix: " << e.err);
    }
    TP_THROW_UNLESS(mat.rows == rows && mat.cols == cols,
                    Location() << ": matrix is " << mat.rows << "x" << mat.cols << ", expected "
                               << rows << "x" << cols);
    mat.convertTo(mat, CV_64F);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) m(r, c) = mat.at<double>(r, c);
    return m;
  }
  std::vector<double> data;
  if (node.isMap()) {  // ROS style {rows, cols, data}
    const int r = (*this).GetInt("rows");
    const int c = (*this).GetInt("cols");
    TP_THROW_UNLESS(r == rows && c == cols, Location() << ": matrix is " << r << "x" << c
                                                       << ", expected " << rows << "x" << cols);
    data = Required("data").AsDoubles();
  } else {
    data = AsDoubles();
  }
  TP_THROW_UNLESS(static_cast<int>(data.size()) == rows * cols,
                  Location() << ": matrix has " << data.size() << " values, expected " << rows
                             << "x" << cols << " = " << rows * cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) m(r, c) = data[r * cols + c];
  return m;
}

double YamlNode::GetDouble(const std::string& key, double fallback) const {
  return Has(key) ? (*this)[key].AsDouble() : fallback;
}
int YamlNode::GetInt(const std::string& key, int fallback) const {
  return Has(key) ? (*this)[key].AsInt() : fallback;
}
std::string YamlNode::GetString(const std::string& key, const std::string& fallback) const {
  return Has(key) ? (*this)[key].AsString() : fallback;
}
bool YamlNode::GetBool(const std::string& key, bool fallback) const {
  return Has(key) ? (*this)[key].AsBool() : fallback;
}

}  // namespace tp
