#pragma once
// A DDS domain participant (RAII) configured from threadneedle's XML profile file.
//
//   tn::transport::ParticipantOptions opts;            // domain: $TN_DDS_DOMAIN, the profile's, or 73
//   auto participant = tn::transport::Participant::create(opts);   // profiles from config/dds/
//   if (!participant) return participant.status();     // e.g. "DDS profile file 'x.xml' is malformed ..."
//   auto pub = tn::transport::Publisher<tn_msgs::Trajectory>::create(*participant, topics::kTrajectory);
//
// The profile file is loaded explicitly and CHECKED: a missing file, a file Fast DDS rejects
// (Fast DDS itself only logs and carries on with defaults) or a file lacking one of the expected
// profiles is a Status naming the file. Fast DDS keeps profiles per process: one process uses
// one profile file (loading a second file that defines the same profile names fails).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "tn/core/config.hpp"
#include "tn/core/status.hpp"
#include "tn/transport/topics.hpp"

namespace tn::transport {

inline constexpr int kMaxDomainId = 232;  ///< UDP port mapping limit.
/// The stack's domain when nothing else sets one: not 0, the default of Fast DDS and ROS 2, so a
/// stray DDS or ROS 2 process on the vehicle's network does not join the stack by accident; below
/// the tests' private domains [100, 230).
inline constexpr int kDefaultDomainId = 73;
inline constexpr const char* kDomainEnv = "TN_DDS_DOMAIN";    ///< Domain id override.
inline constexpr const char* kProfileEnv = "TN_DDS_PROFILE";  ///< Profile file override.
inline constexpr const char* kDefaultProfileFile = "config/dds/threadneedle.xml";
inline constexpr const char* kShmProfileFile = "config/dds/threadneedle-shm.xml";
/// The production profile with DDS Security (PKI-DH, Access-Permissions, AES-GCM-GMAC).
inline constexpr const char* kSecureProfileFile = "config/dds/threadneedle-secure.xml";
inline constexpr const char* kSecurityDirEnv = "TN_DDS_SECURITY_DIR";  ///< Credentials directory.
inline constexpr const char* kIdentityEnv = "TN_DDS_IDENTITY";         ///< Identity override.

struct ParticipantOptions {
  /// DDS domain id, [0, 232]; -1: $TN_DDS_DOMAIN if set, else the `<domainId>` of the profile
  /// file's participant profile `tn_participant` if it has one, else kDefaultDomainId (73). The
  /// profile file is what every daemon and tool of a deployment loads ($TN_DDS_PROFILE), so its
  /// `<domainId>` is the one place to move the whole stack to another domain.
  int domain_id = -1;
  /// XML profile file; "": $TN_DDS_PROFILE if set, else config/dds/threadneedle.xml found from the
  /// working directory or the executable's directory (tn::find_repo_file).
  std::string profile_file;
  /// Participant name shown by discovery tools ("" keeps the profile's name).
  std::string name;
  /// DDS Security, used only when the profile's participant enables the builtin plugins
  /// (config/dds/threadneedle-secure.xml): the identity whose <id>.pem, <id>.key and
  /// <id>.permissions.smime (scripts/make_certs.sh) the participant presents. "": $TN_DDS_IDENTITY,
  /// else `name`. The files are in $TN_DDS_SECURITY_DIR, else security/ next to the profile file;
  /// the profile's relative file:// URIs (CA, governance) resolve there too. A missing or unreadable
  /// file is an error naming it (Fast DDS alone fails participant creation with a log line).
  std::string identity;

  /// YAML keys: domain_id (int, [-1, 232]), profile_file (string), name (string).
  Status load(const ConfigNode& node);
};

/// What a writer or reader profile configures (for checks, tests and `tn spy`).
struct QosSummary {
  bool reliable = false;
  bool transient_local = false;  ///< false: volatile (transient/persistent are not used).
  bool keep_all = false;
  int history_depth = 0;          ///< Keep-last depth (meaningless when keep_all).
  double heartbeat_period_s = 0;  ///< Reliable writers: heartbeat period [s] (0 for readers).
};

/// The domain id for `requested`: an id in [0, 232] as is; -1 → $TN_DDS_DOMAIN → the `<domainId>`
/// of `profile_file`'s participant profile (a file loaded with load_profile_file; "" skips it) →
/// kDefaultDomainId. Errors name the variable or the file.
Expected<int> resolve_domain_id(int requested, const std::string& profile_file = "");
/// The `<domainId>` a loaded profile file sets in its participant profile `tn_participant`
/// (nullopt: it sets none); an error names the file when the profile was not loaded or the id is
/// outside [0, 232].
Expected<std::optional<int>> profile_domain_id(const std::string& profile_file);
/// The profile file for `requested` ("" → $TN_DDS_PROFILE → config/dds/threadneedle.xml).
Expected<std::string> resolve_profile_file(const std::string& requested);

/// Loads `path` into Fast DDS's process-wide profile registry and checks that it defines the
/// participant profile and the writer/reader profile of every QoS class. Idempotent per file.
Status load_profile_file(const std::string& path);
/// The writer / reader QoS a loaded profile file configures for `qos`.
Expected<QosSummary> writer_profile_qos(QosClass qos);
Expected<QosSummary> reader_profile_qos(QosClass qos);
/// "tn_state_writer", "tn_sensor_reader", ...
std::string writer_profile_name(QosClass qos);
std::string reader_profile_name(QosClass qos);

/// A domain participant with one DDS publisher and one DDS subscriber. Cheap to copy (a shared
/// handle); the DDS entities are deleted — and /dev/shm/fastrtps_* released — when the last
/// copy and the last Publisher/Subscriber made from it are gone.
class Participant {
 public:
  static Expected<Participant> create(const ParticipantOptions& options = {});

  int domain_id() const;
  const std::string& profile_file() const;

  struct Impl;
  const std::shared_ptr<Impl>& impl() const { return impl_; }

 private:
  explicit Participant(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<Impl> impl_;
};

}  // namespace tn::transport
