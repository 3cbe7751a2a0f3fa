#pragma once

// The station's DDS topics, their ROS 2 types (the C structs idlc generates from
// station/dds/idl) and their JSON form for `station dds-echo` and `station dds-send`.

#include <chrono>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dds/entities.h"
#include "ros2_messages.h"
#include "tra_station.h"

namespace tra::station::dds {

using JointState = sensor_msgs_msg_dds__JointState_;
using PoseStamped = geometry_msgs_msg_dds__PoseStamped_;
using Image = sensor_msgs_msg_dds__Image_;
using Twist = geometry_msgs_msg_dds__Twist_;
using Float64 = std_msgs_msg_dds__Float64_;
using EpisodeEvent = tra_station_msg_dds__EpisodeEvent_;
using Time = builtin_interfaces_msg_dds__Time_;

template <> struct TypeOf<JointState> { static const dds_topic_descriptor_t* descriptor() { return &sensor_msgs_msg_dds__JointState__desc; } };
template <> struct TypeOf<PoseStamped> { static const dds_topic_descriptor_t* descriptor() { return &geometry_msgs_msg_dds__PoseStamped__desc; } };
template <> struct TypeOf<Image> { static const dds_topic_descriptor_t* descriptor() { return &sensor_msgs_msg_dds__Image__desc; } };
template <> struct TypeOf<Twist> { static const dds_topic_descriptor_t* descriptor() { return &geometry_msgs_msg_dds__Twist__desc; } };
template <> struct TypeOf<Float64> { static const dds_topic_descriptor_t* descriptor() { return &std_msgs_msg_dds__Float64__desc; } };
template <> struct TypeOf<EpisodeEvent> { static const dds_topic_descriptor_t* descriptor() { return &tra_station_msg_dds__EpisodeEvent__desc; } };

/// Topic names as ROS 2 maps them onto DDS ("rt/" + the ROS topic).
inline constexpr const char* kJointStatesTopic = "rt/joint_states";
inline constexpr const char* kEePoseTopic = "rt/ee_pose";
inline constexpr const char* kOverShoulderImageTopic = "rt/camera/over_shoulder/image_raw";
inline constexpr const char* kWristImageTopic = "rt/camera/wrist/image_raw";
inline constexpr const char* kEpisodeEventsTopic = "rt/station/episode_events";
inline constexpr const char* kCmdVelTopic = "rt/cmd_vel";
inline constexpr const char* kGripperCommandTopic = "rt/gripper_command";

/// What a station topic carries.
enum class MessageKind { kJointState, kPoseStamped, kImage, kEpisodeEvent, kTwist, kFloat64 };

struct TopicInfo {
  std::string name;
  MessageKind kind;
  std::string type;       ///< the DDS type name, e.g. "sensor_msgs::msg::dds_::JointState_"
  bool station_publishes; ///< false: the station reads it (commands)
};

/// Every topic the station publishes or reads.
const std::vector<TopicInfo>& station_topics();
/// The topic named `name` ("rt/joint_states"; a name without "rt/" gets it); throws
/// std::invalid_argument naming it and listing the known ones.
const TopicInfo& find_topic(const std::string& name);

/// A ROS time stamp from the wall clock.
Time stamp_now();

/// A sample as JSON: every field by its ROS name; an image's pixels are summarised (byte count
/// and mean), not listed.
nlohmann::json to_json(const JointState& m);
nlohmann::json to_json(const PoseStamped& m);
nlohmann::json to_json(const Image& m);
nlohmann::json to_json(const EpisodeEvent& m);
nlohmann::json to_json(const Twist& m);
nlohmann::json to_json(const Float64& m);

/// A command from JSON: {"linear": {"x", "y", "z"}, "angular": {...}} (missing parts 0) and
/// {"data": x}. Throws std::invalid_argument naming a field that is not a finite number.
Twist twist_from_json(const nlohmann::json& j);
Float64 float64_from_json(const nlohmann::json& j);

}  // namespace tra::station::dds
