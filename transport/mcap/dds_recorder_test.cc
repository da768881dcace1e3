// The recorder's topic filter and option checks (no DDS needed).
#include "transport/mcap/dds_recorder.h"

#include <gtest/gtest.h>

#include "core/check.h"
#include "core/test_support.h"

namespace tp::transport::mcap {
namespace {

TEST(McapRecorderOptions, TopicFilter) {
  RecorderOptions o;
  EXPECT_TRUE(o.Wants("/tf")) << "an empty list records everything";
  o.topics = {"/tf", "tp_*", "/tp/*/camera_info"};
  EXPECT_TRUE(o.Wants("/tf"));
  EXPECT_FALSE(o.Wants("/tf_static")) << "exact names match exactly";
  EXPECT_TRUE(o.Wants("tp_regions"));
  EXPECT_TRUE(o.Wants("tp_"));
  EXPECT_FALSE(o.Wants("/tp/scene/points"));
  EXPECT_FALSE(o.Wants("/tp/t0_h/camera_info")) << "'*' only at the end: a prefix, not a glob";
  EXPECT_FALSE(o.Wants("/tp/*/camera_info/x"));
}

TEST(McapRecorderOptions, CheckNamesTheField) {
  RecorderOptions o;
  o.history_depth = 0;
  EXPECT_NE(InputErrorMessage([&] { o.Check(); }).find("RecorderOptions.history_depth 0"),
            std::string::npos);
  o.history_depth = 10;
  o.topics = {"*"};
  EXPECT_NE(InputErrorMessage([&] { o.Check(); }).find("RecorderOptions.topics: entry '*'"),
            std::string::npos);
  EXPECT_FALSE(TpTransportIdl().empty());
  EXPECT_NE(TpTransportIdl().find("module tp_dds"), std::string::npos)
      << "the omgidl schema is the text of tp_transport.idl";
  EXPECT_NE(TpUserStateIdl().find("struct UserState"), std::string::npos)
      << "the users' states are recorded with the text of tp_user_state.idl";
}

}  // namespace
}  // namespace tp::transport::mcap
