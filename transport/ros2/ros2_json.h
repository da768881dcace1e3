// A JSON view of the ROS 2 messages of ros2_types.h, for tests against independent readers, for
// echo-style tools and for building samples from text.
//
// The form (the same as transport/ros2/ros2_peer.py writes from rosbags' and mcap-ros2-support's
// decoded messages, so the two compare with ==): an object per message with the fields in
// definition order; integers and floats as JSON numbers (doubles as the shortest text that reads
// back to the same value); bool as true/false; strings as strings; uint8[] as one lowercase hex
// string; other fixed arrays and sequences as JSON arrays; nested messages as objects.
#pragma once

#include <string>

#include "core/json.h"

namespace tp::transport::ros2 {

// `sample` is a struct of the type named `ros_name` ("sensor_msgs/msg/PointCloud2" or the DDS
// name). Throws tp::InputError when the type is unknown.
Json MessageToJson(const std::string& ros_name, const void* sample);

// Fills `sample` (zeroed, e.g. a fresh CdrSample) from `j`; strings and sequences are allocated
// with dds_alloc and freed with the sample. Throws tp::InputError naming the field path (e.g.
// "transforms[1].header.frame_id") that is missing, of the wrong JSON type, out of range for its
// integer type, of the wrong array length, or not hex.
void MessageFromJson(const std::string& ros_name, const Json& j, void* sample);

}  // namespace tp::transport::ros2
