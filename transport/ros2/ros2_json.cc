#include "transport/ros2/ros2_json.h"

#include <cstring>
#include <limits>
#include <map>
#include <type_traits>

#include "core/check.h"
#include "transport/ros2/ros2_types.h"

namespace tp::transport::ros2 {
namespace {

// One field list per message type, in definition order; the JSON writer and reader below both walk
// it, so the two directions cannot disagree on names or order.
template <class F>
void Fields(builtin_interfaces_msg_dds__Time_& m, F& f) {
  f("sec", m.sec);
  f("nanosec", m.nanosec);
}
template <class F>
void Fields(std_msgs_msg_dds__Header_& m, F& f) {
  f("stamp", m.stamp);
  f("frame_id", m.frame_id);
}
template <class F>
void Fields(geometry_msgs_msg_dds__Vector3_& m, F& f) {
  f("x", m.x);
  f("y", m.y);
  f("z", m.z);
}
template <class F>
void Fields(geometry_msgs_msg_dds__Point_& m, F& f) {
  f("x", m.x);
  f("y", m.y);
  f("z", m.z);
}
template <class F>
void Fields(geometry_msgs_msg_dds__Quaternion_& m, F& f) {
  f("x", m.x);
  f("y", m.y);
  f("z", m.z);
  f("w", m.w);
}
template <class F>
void Fields(geometry_msgs_msg_dds__Pose_& m, F& f) {
  f("position", m.position);
  f("orientation", m.orientation);
}
template <class F>
void Fields(geometry_msgs_msg_dds__PoseWithCovariance_& m, F& f) {
  f("pose", m.pose);
  f("covariance", m.covariance);
}
template <class F>
void Fields(geometry_msgs_msg_dds__PoseWithCovarianceStamped_& m, F& f) {
  f("header", m.header);
  f("pose", m.pose);
}
template <class F>
void Fields(geometry_msgs_msg_dds__Twist_& m, F& f) {
  f("linear", m.linear);
  f("angular", m.angular);
}
template <class F>
void Fields(geometry_msgs_msg_dds__TwistWithCovariance_& m, F& f) {
  f("twist", m.twist);
  f("covariance", m.covariance);
}
template <class F>
void Fields(geometry_msgs_msg_dds__Transform_& m, F& f) {
  f("translation", m.translation);
  f("rotation", m.rotation);
}
template <class F>
void Fields(geometry_msgs_msg_dds__TransformStamped_& m, F& f) {
  f("header", m.header);
  f("child_frame_id", m.child_frame_id);
  f("transform", m.transform);
}
template <class F>
void Fields(geometry_msgs_msg_dds__Wrench_& m, F& f) {
  f("force", m.force);
  f("torque", m.torque);
}
template <class F>
void Fields(geometry_msgs_msg_dds__WrenchStamped_& m, F& f) {
  f("header", m.header);
  f("wrench", m.wrench);
}
template <class F>
void Fields(tf2_msgs_msg_dds__TFMessage_& m, F& f) {
  f("transforms", m.transforms);
}
template <class F>
void Fields(nav_msgs_msg_dds__Odometry_& m, F& f) {
  f("header", m.header);
  f("child_frame_id", m.child_frame_id);
  f("pose", m.pose);
  f("twist", m.twist);
}
template <class F>
void Fields(sensor_msgs_msg_dds__PointField_& m, F& f) {
  f("name", m.name);
  f("offset", m.offset);
  f("datatype", m.datatype);
  f("count", m.count);
}
template <class F>
void Fields(sensor_msgs_msg_dds__PointCloud2_& m, F& f) {
  f("header", m.header);
  f("height", m.height);
  f("width", m.width);
  f("fields", m.fields);
  f("is_bigendian", m.is_bigendian);
  f("point_step", m.point_step);
  f("row_step", m.row_step);
  f("data", m.data);
  f("is_dense", m.is_dense);
}
template <class F>
void Fields(sensor_msgs_msg_dds__RegionOfInterest_& m, F& f) {
  f("x_offset", m.x_offset);
  f("y_offset", m.y_offset);
  f("height", m.height);
  f("width", m.width);
  f("do_rectify", m.do_rectify);
}
template <class F>
void Fields(sensor_msgs_msg_dds__CameraInfo_& m, F& f) {
  f("header", m.header);
  f("height", m.height);
  f("width", m.width);
  f("distortion_model", m.distortion_model);
  f("d", m.d);
  f("k", m.k);
  f("r", m.r);
  f("p", m.p);
  f("binning_x", m.binning_x);
  f("binning_y", m.binning_y);
  f("roi", m.roi);
}
template <class F>
void Fields(sensor_msgs_msg_dds__CompressedImage_& m, F& f) {
  f("header", m.header);
  f("format", m.format);
  f("data", m.data);
}
template <class F>
void Fields(sensor_msgs_msg_dds__Image_& m, F& f) {
  f("header", m.header);
  f("height", m.height);
  f("width", m.width);
  f("encoding", m.encoding);
  f("is_bigendian", m.is_bigendian);
  f("step", m.step);
  f("data", m.data);
}

template <class S>
constexpr bool kIsSequence = false;
template <>
constexpr bool kIsSequence<dds_sequence_double> = true;
template <>
constexpr bool kIsSequence<dds_sequence_geometry_msgs_msg_dds__TransformStamped_> = true;
template <>
constexpr bool kIsSequence<dds_sequence_sensor_msgs_msg_dds__PointField_> = true;

constexpr char kHex[] = "0123456789abcdef";

struct Writer {
  Json* out;

  template <class T>
  void operator()(const char* name, T& v) {
    (*out)[name] = Value(v);
  }

  static Json Value(char*& s) { return Json(s == nullptr ? "" : s); }
  static Json Value(bool& b) { return Json(b); }
  static Json Value(dds_sequence_uint8& s) {
    std::string hex(2 * static_cast<size_t>(s._length), '0');
    for (uint32_t i = 0; i < s._length; ++i) {
      hex[2 * i] = kHex[s._buffer[i] >> 4];
      hex[2 * i + 1] = kHex[s._buffer[i] & 15];
    }
    return Json(hex);
  }
  template <class T, size_t N>
  static Json Value(T (&a)[N]) {
    Json j = Json::array();
    for (size_t i = 0; i < N; ++i) j.push_back(Value(a[i]));
    return j;
  }
  template <class T>
  static Json Value(T& v) {
    if constexpr (std::is_arithmetic_v<T>) {
      return Json(v);
    } else if constexpr (kIsSequence<T>) {
      Json j = Json::array();
      for (uint32_t i = 0; i < v._length; ++i) j.push_back(Value(v._buffer[i]));
      return j;
    } else {
      Json j = Json::object();
      Writer w{&j};
      Fields(v, w);
      return j;
    }
  }
};

struct Reader {
  const Json* in;
  std::string path;  // of the object being read, "" at the top

  std::string Child(const char* name) const { return path.empty() ? name : path + "." + name; }

  template <class T>
  void operator()(const char* name, T& v) {
    const std::string p = Child(name);
    TP_THROW_UNLESS(in->is_object() && in->contains(name),
                    "ROS 2 message JSON: field '" << p << "' is missing");
    Value(in->at(name), p, v);
  }

  static void Value(const Json& j, const std::string& p, char*& s) {
    TP_THROW_UNLESS(j.is_string(), "ROS 2 message JSON: field '" << p << "' is not a string");
    s = dds_string_dup(j.get_ref<const std::string&>().c_str());
  }
  static void Value(const Json& j, const std::string& p, bool& b) {
    TP_THROW_UNLESS(j.is_boolean(), "ROS 2 message JSON: field '" << p << "' is not a boolean");
    b = j.get<bool>();
  }
  static int Nibble(char c, const std::string& p) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    TP_THROW("ROS 2 message JSON: field '" << p << "': '" << c << "' is not a hex digit");
  }
  static void Value(const Json& j, const std::string& p, dds_sequence_uint8& s) {
    TP_THROW_UNLESS(j.is_string(),
                    "ROS 2 message JSON: field '" << p << "' (uint8[]) is not a hex string");
    const std::string& hex = j.get_ref<const std::string&>();
    TP_THROW_UNLESS(hex.size() % 2 == 0,
                    "ROS 2 message JSON: field '" << p << "': odd number of hex digits");
    const uint32_t n = static_cast<uint32_t>(hex.size() / 2);
    s._buffer = static_cast<uint8_t*>(dds_alloc(n > 0 ? n : 1));
    s._maximum = s._length = n;
    s._release = true;
    for (uint32_t i = 0; i < n; ++i)
      s._buffer[i] = static_cast<uint8_t>(Nibble(hex[2 * i], p) << 4 | Nibble(hex[2 * i + 1], p));
  }
  template <class T, size_t N>
  static void Value(const Json& j, const std::string& p, T (&a)[N]) {
    TP_THROW_UNLESS(j.is_array() && j.size() == N,
                    "ROS 2 message JSON: field '" << p << "' is not an array of " << N);
    for (size_t i = 0; i < N; ++i) Value(j[i], p + "[" + std::to_string(i) + "]", a[i]);
  }
  template <class T>
  static void Value(const Json& j, const std::string& p, T& v) {
    if constexpr (std::is_floating_point_v<T>) {
      TP_THROW_UNLESS(j.is_number(), "ROS 2 message JSON: field '" << p << "' is not a number");
      v = j.get<T>();
    } else if constexpr (std::is_integral_v<T>) {
      TP_THROW_UNLESS(j.is_number_integer(),
                      "ROS 2 message JSON: field '" << p << "' is not an integer");
      const bool in_range =
          j.is_number_unsigned()
              ? j.get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<T>::max())
              : j.get<int64_t>() >= static_cast<int64_t>(std::numeric_limits<T>::min()) &&
                    j.get<int64_t>() <= static_cast<int64_t>(std::numeric_limits<T>::max());
      TP_THROW_UNLESS(in_range, "ROS 2 message JSON: field '" << p << "' = " << j.dump()
                                                              << " is out of range for its type");
      v = j.is_number_unsigned() ? static_cast<T>(j.get<uint64_t>())
                                 : static_cast<T>(j.get<int64_t>());
    } else if constexpr (kIsSequence<T>) {
      TP_THROW_UNLESS(j.is_array(), "ROS 2 message JSON: field '" << p << "' is not an array");
      using E = std::remove_pointer_t<decltype(v._buffer)>;
      const uint32_t n = static_cast<uint32_t>(j.size());
      v._buffer = static_cast<E*>(dds_alloc(sizeof(E) * (n > 0 ? n : 1)));
      std::memset(v._buffer, 0, sizeof(E) * (n > 0 ? n : 1));
      v._maximum = v._length = n;
      v._release = true;
      for (uint32_t i = 0; i < n; ++i) Value(j[i], p + "[" + std::to_string(i) + "]", v._buffer[i]);
    } else {
      TP_THROW_UNLESS(j.is_object(), "ROS 2 message JSON: field '" << p << "' is not an object");
      Reader r{&j, p};
      Fields(v, r);
    }
  }
};

struct Codec {
  Json (*to_json)(const void*);
  void (*from_json)(const Json&, void*);
};

template <class T>
Codec MakeCodec() {
  return {[](const void* s) { return Writer::Value(*static_cast<T*>(const_cast<void*>(s))); },
          [](const Json& j, void* s) { Reader::Value(j, "", *static_cast<T*>(s)); }};
}

const Codec& FindCodec(const std::string& name) {
  static const std::map<std::string, Codec> codecs = {
      {"builtin_interfaces/msg/Time", MakeCodec<builtin_interfaces_msg_dds__Time_>()},
      {"std_msgs/msg/Header", MakeCodec<std_msgs_msg_dds__Header_>()},
      {"geometry_msgs/msg/Vector3", MakeCodec<geometry_msgs_msg_dds__Vector3_>()},
      {"geometry_msgs/msg/Point", MakeCodec<geometry_msgs_msg_dds__Point_>()},
      {"geometry_msgs/msg/Quaternion", MakeCodec<geometry_msgs_msg_dds__Quaternion_>()},
      {"geometry_msgs/msg/Pose", MakeCodec<geometry_msgs_msg_dds__Pose_>()},
      {"geometry_msgs/msg/PoseWithCovariance",
       MakeCodec<geometry_msgs_msg_dds__PoseWithCovariance_>()},
      {"geometry_msgs/msg/PoseWithCovarianceStamped",
       MakeCodec<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>()},
      {"geometry_msgs/msg/Twist", MakeCodec<geometry_msgs_msg_dds__Twist_>()},
      {"geometry_msgs/msg/TwistWithCovariance",
       MakeCodec<geometry_msgs_msg_dds__TwistWithCovariance_>()},
      {"geometry_msgs/msg/Transform", MakeCodec<geometry_msgs_msg_dds__Transform_>()},
      {"geometry_msgs/msg/TransformStamped", MakeCodec<geometry_msgs_msg_dds__TransformStamped_>()},
      {"geometry_msgs/msg/Wrench", MakeCodec<geometry_msgs_msg_dds__Wrench_>()},
      {"geometry_msgs/msg/WrenchStamped", MakeCodec<geometry_msgs_msg_dds__WrenchStamped_>()},
      {"tf2_msgs/msg/TFMessage", MakeCodec<tf2_msgs_msg_dds__TFMessage_>()},
      {"nav_msgs/msg/Odometry", MakeCodec<nav_msgs_msg_dds__Odometry_>()},
      {"sensor_msgs/msg/PointField", MakeCodec<sensor_msgs_msg_dds__PointField_>()},
      {"sensor_msgs/msg/PointCloud2", MakeCodec<sensor_msgs_msg_dds__PointCloud2_>()},
      {"sensor_msgs/msg/RegionOfInterest", MakeCodec<sensor_msgs_msg_dds__RegionOfInterest_>()},
      {"sensor_msgs/msg/CameraInfo", MakeCodec<sensor_msgs_msg_dds__CameraInfo_>()},
      {"sensor_msgs/msg/CompressedImage", MakeCodec<sensor_msgs_msg_dds__CompressedImage_>()},
      {"sensor_msgs/msg/Image", MakeCodec<sensor_msgs_msg_dds__Image_>()},
  };
  const std::string ros_name = FindRos2Type(name).ros_name;  // throws when unknown
  const auto it = codecs.find(ros_name);
  TP_THROW_UNLESS(it != codecs.end(), "ROS 2 type '" << name << "': no JSON view");
  return it->second;
}

}  // namespace

Json MessageToJson(const std::string& ros_name, const void* sample) {
  return FindCodec(ros_name).to_json(sample);
}

void MessageFromJson(const std::string& ros_name, const Json& j, void* sample) {
  FindCodec(ros_name).from_json(j, sample);
}

}  // namespace tp::transport::ros2
