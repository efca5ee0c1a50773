#include "tn/transport/topics.hpp"

namespace tn::transport {

const char* profile_base(QosClass qos) {
  switch (qos) {
    case QosClass::kState:
      return "tn_state";
    case QosClass::kSensor:
      return "tn_sensor";
    case QosClass::kCommand:
      return "tn_command";
    case QosClass::kEvent:
      return "tn_event";
  }
  return "tn_unknown";
}

const char* to_string(QosClass qos) {
  switch (qos) {
    case QosClass::kState:
      return "state";
    case QosClass::kSensor:
      return "sensor";
    case QosClass::kCommand:
      return "command";
    case QosClass::kEvent:
      return "event";
  }
  return "unknown";
}

std::optional<TopicInfo> find_topic(std::string_view name) {
  for (const auto& t : kTopics)
    if (t.name == name) return t;
  return std::nullopt;
}

}  // namespace tn::transport
