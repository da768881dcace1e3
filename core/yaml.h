// Reading YAML files with OpenCV's FileStorage, with errors that name the file and the field.
//
// FileStorage insists on a "%YAML:1.0" first line; files written by other tools (ROS camera_info,
// hand-written scene files) lack it. OpenYaml() adds it when missing, so every project file may be
// plain YAML. Every accessor throws tp::InputError naming `file: context.field` on a missing field,
// a value of the wrong type or a matrix of the wrong size.
#pragma once

#include <Eigen/Core>
#include <opencv2/core/persistence.hpp>
#include <string>
#include <vector>

namespace tp {

// An opened YAML document plus the path used in error messages.
class YamlReader {
 public:
  // Throws InputError if the file is missing, unreadable or not valid YAML.
  explicit YamlReader(const std::string& path);
  // Parses YAML text held in memory; `name` stands for the path in messages.
  static YamlReader FromString(const std::string& text, const std::string& name);

  const std::string& path() const { return path_; }
  cv::FileNode root() const { return fs_.root(); }

 private:
  YamlReader() = default;
  void Open(const std::string& text);
  std::string path_;
  cv::FileStorage fs_;
};

// A node together with its location (file and dotted field path) for messages.
struct YamlNode {
  cv::FileNode node;
  std::string file;
  std::string where;  // e.g. "cameras[2].K"; empty at the root.

  static YamlNode Root(const YamlReader& r) { return {r.root(), r.path(), ""}; }

  // "file: where" or "file" at the root.
  std::string Location() const;
  bool Has(const std::string& key) const;
  YamlNode operator[](const std::string& key) const;  // child (may be missing)
  YamlNode At(int index) const;                       // sequence element
  YamlNode Required(const std::string& key) const;    // throws if missing
  int size() const;  // number of elements of a sequence or map (0 if missing)
  bool IsSeq() const { return node.isSeq(); }

  double AsDouble() const;
  int AsInt() const;
  std::string AsString() const;
  bool AsBool() const;  // accepts true/false, 1/0
  std::vector<double> AsDoubles() const;
  std::vector<std::string> AsStrings() const;
  // A rows x cols matrix given as an opencv-matrix, a flat list of rows*cols numbers, or a
  // ROS-style map {rows, cols, data}. Throws naming the field when the size differs.
  Eigen::MatrixXd AsMatrix(int rows, int cols) const;

  double GetDouble(const std::string& key) const { return Required(key).AsDouble(); }
  double GetDouble(const std::string& key, double fallback) const;
  int GetInt(const std::string& key) const { return Required(key).AsInt(); }
  int GetInt(const std::string& key, int fallback) const;
  std::string GetString(const std::string& key) const { return Required(key).AsString(); }
  std::string GetString(const std::string& key, const std::string& fallback) const;
  bool GetBool(const std::string& key, bool fallback) const;
};

// Reads a whole text file; throws InputError naming the file when it cannot be read.
std::string ReadTextFile(const std::string& path);
// Writes a whole text file atomically (temporary file + rename); throws naming the file on failure.
void WriteTextFile(const std::string& path, const std::string& text);

}  // namespace tp
