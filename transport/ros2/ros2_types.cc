#include "transport/ros2/ros2_types.h"

#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsrt/endian.h>

#include <cctype>
#include <cstring>
#include <set>
#include <sstream>

#include "core/check.h"

namespace tp::transport::ros2 {
namespace {

// ROS 2 CDR is little-endian; PointCloud2 data is copied from host floats (ros2_bridge.cc).
static_assert(DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN,
              "ROS 2 messages are built on a little-endian host");

constexpr uint32_t kXcdr1 = 1;  // CDR_ENC_VERSION_1 (dds/ddsi/q_protocol.h): ROS 2's plain CDR

// The .msg field lists (ROS 2 Humble; the same in Iron and Jazzy), without comments.
std::vector<Ros2TypeInfo> MakeTypes() {
  return {
      {"builtin_interfaces/msg/Time",
       &builtin_interfaces_msg_dds__Time__desc,
       "int32 sec\nuint32 nanosec\n",
       {}},
      {"std_msgs/msg/Header",
       &std_msgs_msg_dds__Header__desc,
       "builtin_interfaces/Time stamp\nstring frame_id\n",
       {"builtin_interfaces/msg/Time"}},
      {"geometry_msgs/msg/Vector3",
       &geometry_msgs_msg_dds__Vector3__desc,
       "float64 x\nfloat64 y\nfloat64 z\n",
       {}},
      {"geometry_msgs/msg/Point",
       &geometry_msgs_msg_dds__Point__desc,
       "float64 x\nfloat64 y\nfloat64 z\n",
       {}},
      {"geometry_msgs/msg/Quaternion",
       &geometry_msgs_msg_dds__Quaternion__desc,
       "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
       {}},
      {"geometry_msgs/msg/Pose",
       &geometry_msgs_msg_dds__Pose__desc,
       "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
       {"geometry_msgs/msg/Point", "geometry_msgs/msg/Quaternion"}},
      {"geometry_msgs/msg/PoseWithCovariance",
       &geometry_msgs_msg_dds__PoseWithCovariance__desc,
       "geometry_msgs/Pose pose\nfloat64[36] covariance\n",
       {"geometry_msgs/msg/Pose"}},
      {"geometry_msgs/msg/PoseWithCovarianceStamped",
       &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc,
       "std_msgs/Header header\ngeometry_msgs/PoseWithCovariance pose\n",
       {"std_msgs/msg/Header", "geometry_msgs/msg/PoseWithCovariance"}},
      {"geometry_msgs/msg/Twist",
       &geometry_msgs_msg_dds__Twist__desc,
       "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
       {"geometry_msgs/msg/Vector3"}},
      {"geometry_msgs/msg/TwistWithCovariance",
       &geometry_msgs_msg_dds__TwistWithCovariance__desc,
       "geometry_msgs/Twist twist\nfloat64[36] covariance\n",
       {"geometry_msgs/msg/Twist"}},
      {"geometry_msgs/msg/Transform",
       &geometry_msgs_msg_dds__Transform__desc,
       "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
       {"geometry_msgs/msg/Vector3", "geometry_msgs/msg/Quaternion"}},
      {"geometry_msgs/msg/TransformStamped",
       &geometry_msgs_msg_dds__TransformStamped__desc,
       "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
       {"std_msgs/msg/Header", "geometry_msgs/msg/Transform"}},
      {"geometry_msgs/msg/Wrench",
       &geometry_msgs_msg_dds__Wrench__desc,
       "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n",
       {"geometry_msgs/msg/Vector3"}},
      {"geometry_msgs/msg/WrenchStamped",
       &geometry_msgs_msg_dds__WrenchStamped__desc,
       "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n",
       {"std_msgs/msg/Header", "geometry_msgs/msg/Wrench"}},
      {"tf2_msgs/msg/TFMessage",
       &tf2_msgs_msg_dds__TFMessage__desc,
       "geometry_msgs/TransformStamped[] transforms\n",
       {"geometry_msgs/msg/TransformStamped"}},
      {"nav_msgs/msg/Odometry",
       &nav_msgs_msg_dds__Odometry__desc,
       "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
       "geometry_msgs/TwistWithCovariance twist\n",
       {"std_msgs/msg/Header", "geometry_msgs/msg/PoseWithCovariance",
        "geometry_msgs/msg/TwistWithCovariance"}},
      {"sensor_msgs/msg/PointField",
       &sensor_msgs_msg_dds__PointField__desc,
       "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\n"
       "uint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\n"
       "string name\nuint32 offset\nuint8 datatype\nuint32 count\n",
       {}},
      {"sensor_msgs/msg/PointCloud2",
       &sensor_msgs_msg_dds__PointCloud2__desc,
       "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\n"
       "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n",
       {"std_msgs/msg/Header", "sensor_msgs/msg/PointField"}},
      {"sensor_msgs/msg/RegionOfInterest",
       &sensor_msgs_msg_dds__RegionOfInterest__desc,
       "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
       {}},
      {"sensor_msgs/msg/CameraInfo",
       &sensor_msgs_msg_dds__CameraInfo__desc,
       "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n"
       "float64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\n"
       "uint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
       {"std_msgs/msg/Header", "sensor_msgs/msg/RegionOfInterest"}},
      {"sensor_msgs/msg/CompressedImage",
       &sensor_msgs_msg_dds__CompressedImage__desc,
       "std_msgs/Header header\nstring format\nuint8[] data\n",
       {"std_msgs/msg/Header"}},
      {"sensor_msgs/msg/Image",
       &sensor_msgs_msg_dds__Image__desc,
       "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n"
       "uint8 is_bigendian\nuint32 step\nuint8[] data\n",
       {"std_msgs/msg/Header"}},
  };
}

// "pkg/msg/Name" -> {"pkg", "Name"}; empty when not of that form.
bool SplitRosName(const std::string& ros_name, std::string* pkg, std::string* name) {
  const size_t a = ros_name.find("/msg/");
  if (a == std::string::npos || a == 0 || a + 5 >= ros_name.size()) return false;
  *pkg = ros_name.substr(0, a);
  *name = ros_name.substr(a + 5);
  return pkg->find('/') == std::string::npos && name->find('/') == std::string::npos;
}

// Dependencies in depth-first order, each once.
void CollectDepends(const std::string& ros_name, std::vector<std::string>* order,
                    std::set<std::string>* seen) {
  for (const char* dep : FindRos2Type(ros_name).depends) {
    if (!seen->insert(dep).second) continue;
    order->push_back(dep);
    CollectDepends(dep, order, seen);
  }
}

}  // namespace

const std::vector<Ros2TypeInfo>& Ros2Types() {
  static const std::vector<Ros2TypeInfo> types = MakeTypes();
  return types;
}

const Ros2TypeInfo& FindRos2Type(const std::string& name) {
  for (const Ros2TypeInfo& t : Ros2Types())
    if (name == t.ros_name || name == t.desc->m_typename) return t;
  TP_THROW("ROS 2 type '" << name << "': not one of the types of transport/idl/ros2_msgs.idl");
}

std::string DdsTypeName(const std::string& ros_name) {
  std::string pkg, name;
  TP_THROW_UNLESS(SplitRosName(ros_name, &pkg, &name),
                  "ROS 2 type name '" << ros_name << "': expected pkg/msg/Name");
  return pkg + "::msg::dds_::" + name + "_";
}

std::string DdsTopicName(const std::string& ros_topic) {
  std::string t = ros_topic;
  if (!t.empty() && t[0] == '/') t = t.substr(1);
  TP_THROW_UNLESS(!t.empty(), "ROS 2 topic '" << ros_topic << "': empty");
  TP_THROW_UNLESS(t.back() != '/' && t.find("//") == std::string::npos,
                  "ROS 2 topic '" << ros_topic << "': empty name component");
  for (char c : t)
    TP_THROW_UNLESS(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '/',
                    "ROS 2 topic '" << ros_topic << "': character '" << c
                                    << "' is not allowed (letters, digits, '_', '/')");
  TP_THROW_UNLESS(!std::isdigit(static_cast<unsigned char>(t[0])),
                  "ROS 2 topic '" << ros_topic << "': starts with a digit");
  return "rt/" + t;
}

std::string Ros2MsgSchema(const std::string& ros_name) {
  const Ros2TypeInfo& top = FindRos2Type(ros_name);
  std::vector<std::string> deps;
  std::set<std::string> seen;
  CollectDepends(top.ros_name, &deps, &seen);
  std::ostringstream s;
  s << top.definition;
  for (const std::string& d : deps) {
    std::string pkg, name;
    SplitRosName(d, &pkg, &name);
    s << std::string(80, '=') << "\nMSG: " << pkg << "/" << name << "\n"
      << FindRos2Type(d).definition;
  }
  return s.str();
}

CdrSample::CdrSample(const dds_topic_descriptor_t* desc)
    : desc_(desc), sample_(dds_alloc(desc->m_size)) {
  std::memset(sample_, 0, desc->m_size);
}

CdrSample::~CdrSample() { dds_sample_free(sample_, desc_, DDS_FREE_ALL); }

void CdrSample::Clear() {
  dds_sample_free(sample_, desc_, DDS_FREE_CONTENTS);
  std::memset(sample_, 0, desc_->m_size);
}

std::vector<uint8_t> SerializeCdr(const void* sample, const dds_topic_descriptor_t* desc) {
  dds_ostreamLE_t os;
  dds_ostreamLE_init(&os, 256, kXcdr1);
  const uint32_t* end = dds_stream_writeLE(&os, static_cast<const char*>(sample), desc->m_ops);
  std::vector<uint8_t> out;
  if (end != nullptr) {
    out.assign(4 + static_cast<size_t>(os.x.m_index), 0);
    out[1] = 0x01;  // 00 01: CDR_LE; options 00 00
    if (os.x.m_index > 0) std::memcpy(out.data() + 4, os.x.m_buffer, os.x.m_index);
  }
  dds_ostreamLE_fini(&os);
  TP_THROW_UNLESS(end != nullptr, "SerializeCdr(" << desc->m_typename
                                                  << "): Cyclone refused the sample (a null "
                                                     "string or a sequence over its bound)");
  return out;
}

size_t DeserializeCdr(const uint8_t* data, size_t size, const dds_topic_descriptor_t* desc,
                      void* sample, const std::string& context) {
  TP_THROW_UNLESS(size >= 4, context << " (" << desc->m_typename << "): " << size
                                     << " bytes, shorter than the 4-byte encapsulation header");
  TP_THROW_UNLESS(size - 4 <= UINT32_MAX, context << ": " << size << " bytes is too large");
  const bool little = data[0] == 0x00 && data[1] == 0x01;
  const bool big = data[0] == 0x00 && data[1] == 0x00;
  TP_THROW_UNLESS(little || big,
                  context << " (" << desc->m_typename << "): encapsulation " << std::hex
                          << static_cast<int>(data[0]) << " " << static_cast<int>(data[1])
                          << " is not plain CDR (00 01 little- or 00 00 big-endian)");
  // Normalisation validates (and byte-swaps in place), so it works on a copy.
  std::vector<char> body(data + 4, data + size);
  const uint32_t body_size = static_cast<uint32_t>(body.size());
  uint32_t used = 0;
  const bool bswap = big == (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN);
  const uint32_t* ok =
      dds_stream_normalize_data(body.data(), &used, body_size, bswap, kXcdr1, desc->m_ops);
  TP_THROW_UNLESS(ok != nullptr, context << " (" << desc->m_typename << ", " << size
                                         << " bytes): the body does not fit the type (truncated, "
                                            "a length beyond the end, or an invalid boolean)");
  dds_istream_t is;
  dds_istream_init(&is, body_size, body.data(), kXcdr1);
  dds_stream_read(&is, static_cast<char*>(sample), desc->m_ops);
  dds_istream_fini(&is);
  return used;
}

}  // namespace tp::transport::ros2
