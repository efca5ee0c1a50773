#pragma once
// Shared between the transport sources: the participant's DDS entities.

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <map>
#include <mutex>
#include <string>

#include "tn/core/status.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/pubsub.hpp"

namespace tn::transport {

using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
using Duration_t = eprosima::fastrtps::Duration_t;

struct Participant::Impl {
  eprosima::fastdds::dds::DomainParticipant* participant = nullptr;
  eprosima::fastdds::dds::Publisher* publisher = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber = nullptr;
  int domain_id = 0;
  std::string profile_file;

  std::mutex mu;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics;  // name → topic, owned by the participant

  ~Impl();
  /// The topic (created once per participant), with its type registered; checks the type
  /// against kTopics and resolves the QoS class.
  Expected<eprosima::fastdds::dds::Topic*> topic(const detail::EndpointSpec& spec, QosClass* qos_out);
};

/// DDS Security: when `qos` (from the profile file `profile_file`) enables the builtin plugins,
/// resolves its relative file: URIs against the security directory and adds the identity's
/// certificate, key and permissions (ParticipantOptions::identity); checks every file. Sets
/// `*identity_out` to the identity used ("" when the profile has no security).
Status apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const std::string& profile_file,
                      const ParticipantOptions& options, std::string* identity_out = nullptr);

/// "text (return code N)" for a Fast DDS ReturnCode_t value.
std::string return_code_text(int code);

}  // namespace tn::transport
