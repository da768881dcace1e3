#include "core/yaml.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>

#include "core/check.h"
#include "core/test_support.h"

namespace tp {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

TEST(YamlTest, ReadsPlainYamlWithOrWithoutTheOpenCvHeader) {
  for (const std::string& header :
       {std::string(""), std::string("%YAML:1.0\n---\n"), std::string("%YAML 1.2\n---\n")}) {
    const YamlReader r =
        YamlReader::FromString(header + "a: 3\nb: [1.5, 2]\nc: {d: hello}\n", "mem.yaml");
    const YamlNode root = YamlNode::Root(r);
    EXPECT_EQ(root.GetInt("a"), 3) << header;
    EXPECT_EQ(root["b"].AsDoubles(), (std::vector<double>{1.5, 2.0}));
    EXPECT_EQ(root["c"].GetString("d"), "hello");
    EXPECT_EQ(root.GetDouble("missing", 7.5), 7.5);
  }
}

TEST(YamlTest, MatricesInThreeSpellings) {
  const YamlReader r = YamlReader::FromString(
      "flat: [1, 2, 3, 4, 5, 6]\n"
      "ros: {rows: 2, cols: 3, data: [1, 2, 3, 4, 5, 6]}\n"
      "cv: !!opencv-matrix\n  rows: 2\n  cols: 3\n  dt: d\n  data: [1, 2, 3, 4, 5, 6]\n",
      "m.yaml");
  const YamlNode root = YamlNode::Root(r);
  Eigen::MatrixXd expected(2, 3);
  expected << 1, 2, 3, 4, 5, 6;
  EXPECT_EQ(root["flat"].AsMatrix(2, 3), expected);
  EXPECT_EQ(root["ros"].AsMatrix(2, 3), expected);
  EXPECT_EQ(root["cv"].AsMatrix(2, 3), expected);
  EXPECT_THAT(InputErrorMessage([&] { root["flat"].AsMatrix(3, 3); }),
              AllOf(HasSubstr("m.yaml: flat"), HasSubstr("6 values, expected 3x3")));
  EXPECT_THAT(InputErrorMessage([&] { root["ros"].AsMatrix(3, 2); }),
              AllOf(HasSubstr("m.yaml: ros"), HasSubstr("2x3, expected 3x2")));
  EXPECT_THAT(InputErrorMessage([&] { root["cv"].AsMatrix(1, 6); }),
              AllOf(HasSubstr("m.yaml: cv"), HasSubstr("expected 1x6")));
}

TEST(YamlTest, ErrorsNameTheFileAndTheField) {
  const YamlReader r =
      YamlReader::FromString("cams:\n  - {name: a, f: x}\n  - {name: b}\n", "rig.yaml");
  const YamlNode root = YamlNode::Root(r);
  EXPECT_THAT(InputErrorMessage([&] { root["cams"].At(1).GetDouble("f"); }),
              HasSubstr("rig.yaml: missing field 'cams[1].f'"));
  EXPECT_THAT(InputErrorMessage([&] { root["cams"].At(0).GetDouble("f"); }),
              AllOf(HasSubstr("rig.yaml: cams[0].f"), HasSubstr("expected a number")));
  EXPECT_THAT(InputErrorMessage([&] { root["cams"].At(5); }), HasSubstr("no element 5"));
  EXPECT_THAT(InputErrorMessage([] { YamlReader("/nonexistent/x.yaml"); }),
              HasSubstr("/nonexistent/x.yaml: file not found"));
  EXPECT_THAT(InputErrorMessage([] { YamlReader::FromString("a: [1, 2\n", "broken.yaml"); }),
              AllOf(HasSubstr("broken.yaml"), HasSubstr("not valid YAML")));
}

TEST(YamlTest, WriteTextFileIsAtomicAndCreatesFolders) {
  const std::string dir = testing::MakeTempDir("tp_yaml");
  const std::string path = dir + "/sub/dir/file.txt";
  WriteTextFile(path, "hello\n");
  EXPECT_EQ(ReadTextFile(path), "hello\n");
  WriteTextFile(path, "again\n");
  EXPECT_EQ(ReadTextFile(path), "again\n");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

}  // namespace
}  // namespace tp
