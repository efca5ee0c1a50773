#include "tn/transport/participant.hpp"

#include <fastrtps/attributes/PublisherAttributes.h>
#include <fastrtps/attributes/SubscriberAttributes.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/dds/topic/qos/TopicQos.hpp>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <vector>

#include "internal.hpp"
#include "tn/core/log.hpp"
#include "tn/core/vehicle.hpp"
#include "tn/transport/msgs.hpp"
#include "tn/transport/shm_files.hpp"

namespace tn::transport {

namespace dds = eprosima::fastdds::dds;
namespace xml = eprosima::fastrtps::xmlparser;

std::string return_code_text(int code) {
  switch (code) {
    case ReturnCode_t::RETCODE_OK:
      return "ok";
    case ReturnCode_t::RETCODE_ERROR:
      return "error";
    case ReturnCode_t::RETCODE_UNSUPPORTED:
      return "unsupported";
    case ReturnCode_t::RETCODE_BAD_PARAMETER:
      return "bad parameter";
    case ReturnCode_t::RETCODE_PRECONDITION_NOT_MET:
      return "precondition not met";
    case ReturnCode_t::RETCODE_OUT_OF_RESOURCES:
      return "out of resources";
    case ReturnCode_t::RETCODE_NOT_ENABLED:
      return "not enabled";
    case ReturnCode_t::RETCODE_IMMUTABLE_POLICY:
      return "immutable policy";
    case ReturnCode_t::RETCODE_INCONSISTENT_POLICY:
      return "inconsistent policy";
    case ReturnCode_t::RETCODE_ALREADY_DELETED:
      return "already deleted";
    case ReturnCode_t::RETCODE_TIMEOUT:
      return "timeout";
    case ReturnCode_t::RETCODE_NO_DATA:
      return "no data";
    case ReturnCode_t::RETCODE_ILLEGAL_OPERATION:
      return "illegal operation";
    default:
      return str("return code ", code);
  }
}

// ---------------------------------------------------------------- options

Status ParticipantOptions::load(const ConfigNode& node) {
  TN_RETURN_IF_ERROR(node.get("domain_id", domain_id, Range::Closed(-1, kMaxDomainId)));
  TN_RETURN_IF_ERROR(node.get("profile_file", profile_file));
  TN_RETURN_IF_ERROR(node.get("name", name));
  return Status::Ok();
}

Expected<int> resolve_domain_id(int requested, const std::string& profile_file) {
  if (requested >= 0) {
    if (requested > kMaxDomainId)
      return InvalidArgument("DDS domain id ", requested, " is outside [0, ", kMaxDomainId, "]");
    return requested;
  }
  if (requested != -1)
    return InvalidArgument("DDS domain id ", requested, " is outside [0, ", kMaxDomainId, "] (or -1)");
  const char* env = std::getenv(kDomainEnv);
  if (env != nullptr && *env != '\0') {
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(env, &end, 10);
    if (errno != 0 || end == env || *end != '\0' || v < 0 || v > kMaxDomainId)
      return InvalidArgument("$", kDomainEnv, " = '", env, "' is not a DDS domain id in [0, ", kMaxDomainId, "]");
    return static_cast<int>(v);
  }
  if (!profile_file.empty()) {
    auto from_profile = profile_domain_id(profile_file);
    if (!from_profile) return from_profile.status();
    if (*from_profile) return **from_profile;
  }
  return kDefaultDomainId;
}

Status apply_security(dds::DomainParticipantQos& qos, const std::string& profile_file,
                      const ParticipantOptions& options, std::string* identity_out) {
  namespace fs = std::filesystem;
  if (identity_out) identity_out->clear();
  auto& props = qos.properties().properties();
  const bool secure = std::any_of(props.begin(), props.end(), [](const auto& p) {
    return p.name() == "dds.sec.auth.plugin" || p.name() == "dds.sec.access.plugin" ||
           p.name() == "dds.sec.crypto.plugin";
  });
  if (!secure) return Status::Ok();
  std::string identity;
  if (const char* env = std::getenv(kIdentityEnv); env && *env)
    identity = env;
  else if (!options.identity.empty())
    identity = options.identity;
  else
    identity = options.name;
  if (identity.empty() || identity.find_first_of("/\\") != std::string::npos || identity[0] == '.')
    return InvalidArgument("DDS profile file '", profile_file, "' enables DDS Security, but the identity '", identity,
                           "' is not a name (set $", kIdentityEnv, ")");
  std::error_code ec;
  fs::path dir;
  if (const char* env = std::getenv(kSecurityDirEnv); env && *env)
    dir = env;
  else
    dir = fs::path(profile_file).parent_path() / "security";
  dir = fs::absolute(dir, ec);
  const std::string hint =
      str(" (DDS Security of profile '", profile_file, "', identity '", identity,
          "'; credentials from scripts/make_certs.sh ", dir.string(), ", or set $", kSecurityDirEnv, ")");
  auto check = [&](const fs::path& f, const std::string& what) -> Status {
    std::ifstream in(f);
    if (!fs::is_regular_file(f, ec))
      return Error(ErrorCode::kNotFound, what, " '", f.string(), "' does not exist", hint);
    if (!in) return Error(ErrorCode::kIo, what, " '", f.string(), "' is not readable by this user", hint);
    return Status::Ok();
  };
  for (auto& p : props) {
    const std::string& v = p.value();
    // Fast DDS's URIs are file://PATH; a relative PATH is relative to the security directory.
    if (v.rfind("file://", 0) != 0) continue;
    fs::path f = v.substr(7);
    if (f.is_relative()) f = dir / f;
    TN_RETURN_IF_ERROR(check(f, p.name()));
    p.value() = "file://" + f.string();
  }
  const fs::path cert = dir / (identity + ".pem"), key = dir / (identity + ".key"),
                 perm = dir / (identity + ".permissions.smime");
  TN_RETURN_IF_ERROR(check(cert, "identity certificate"));
  TN_RETURN_IF_ERROR(check(key, "private key"));
  TN_RETURN_IF_ERROR(check(perm, "permissions"));
  auto set = [&](const std::string& name, const std::string& value) {
    for (auto& p : props)
      if (p.name() == name) {
        p.value() = value;
        return;
      }
    qos.properties().properties().emplace_back(name, value);
  };
  set("dds.sec.auth.builtin.PKI-DH.identity_certificate", "file://" + cert.string());
  set("dds.sec.auth.builtin.PKI-DH.private_key", "file://" + key.string());
  set("dds.sec.access.builtin.Access-Permissions.permissions", "file://" + perm.string());
  if (identity_out) *identity_out = identity;
  return Status::Ok();
}

Expected<std::string> resolve_profile_file(const std::string& requested) {
  if (!requested.empty()) return requested;
  const char* env = std::getenv(kProfileEnv);
  if (env != nullptr && *env != '\0') return std::string(env);
  std::string found = find_repo_file(kDefaultProfileFile);
  if (found.empty())
    return Error(ErrorCode::kNotFound, "DDS profile file '", kDefaultProfileFile,
                 "' not found from the working directory or the executable (set $", kProfileEnv, " or pass a file)");
  return found;
}

// ---------------------------------------------------------------- profiles

std::string writer_profile_name(QosClass qos) { return str(profile_base(qos), "_writer"); }
std::string reader_profile_name(QosClass qos) { return str(profile_base(qos), "_reader"); }

namespace {

std::mutex g_profiles_mu;
std::map<std::string, Status> g_profile_results;  // canonical path → outcome of loading it
std::string g_first_loaded;                       // first file loaded successfully

/// True if the file's text declares `profile_name="name"` (or with single quotes). The registry
/// is process-wide, so a profile found there may come from another file.
bool declares_profile(const std::string& text, const std::string& name) {
  static const std::string kAttr = "profile_name";
  auto skip_space = [&](std::size_t i) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    return i;
  };
  for (std::size_t at = text.find(kAttr); at != std::string::npos; at = text.find(kAttr, at + 1)) {
    std::size_t i = skip_space(at + kAttr.size());
    if (i >= text.size() || text[i] != '=') continue;
    i = skip_space(i + 1);
    if (i >= text.size() || (text[i] != '"' && text[i] != '\'')) continue;
    const char quote = text[i];
    if (text.compare(i + 1, name.size(), name) == 0 && i + 1 + name.size() < text.size() &&
        text[i + 1 + name.size()] == quote)
      return true;
  }
  return false;
}

Status check_expected_profiles(const std::string& path) {
  std::ifstream in(path);
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string text = buf.str();
  std::vector<std::string> names = {std::string(kParticipantProfile)};
  for (QosClass c : kQosClasses) {
    names.push_back(writer_profile_name(c));
    names.push_back(reader_profile_name(c));
  }
  for (const auto& n : names)
    if (!declares_profile(text, n))
      return Error(ErrorCode::kNotFound, "DDS profile file '", path, "' does not define the profile '", n, "'");

  eprosima::fastrtps::ParticipantAttributes pa;
  if (xml::XMLProfileManager::fillParticipantAttributes(std::string(kParticipantProfile), pa, false) !=
      xml::XMLP_ret::XML_OK)
    return Error(ErrorCode::kNotFound, "DDS profile file '", path, "' lacks the participant profile '",
                 kParticipantProfile, "'");
  for (QosClass c : kQosClasses) {
    eprosima::fastrtps::PublisherAttributes wa;
    if (xml::XMLProfileManager::fillPublisherAttributes(writer_profile_name(c), wa, false) != xml::XMLP_ret::XML_OK)
      return Error(ErrorCode::kNotFound, "DDS profile file '", path, "' lacks the data_writer profile '",
                   writer_profile_name(c), "' (QoS class ", to_string(c), ")");
    eprosima::fastrtps::SubscriberAttributes ra;
    if (xml::XMLProfileManager::fillSubscriberAttributes(reader_profile_name(c), ra, false) != xml::XMLP_ret::XML_OK)
      return Error(ErrorCode::kNotFound, "DDS profile file '", path, "' lacks the data_reader profile '",
                   reader_profile_name(c), "' (QoS class ", to_string(c), ")");
  }
  return Status::Ok();
}

}  // namespace

Status load_profile_file(const std::string& path) {
  if (path.empty()) return InvalidArgument("DDS profile file: empty path");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return Error(ErrorCode::kNotFound, "DDS profile file '", path, "' does not exist or is not a regular file");
  std::string key = std::filesystem::weakly_canonical(path, ec).string();
  if (ec) key = path;

  std::lock_guard<std::mutex> lock(g_profiles_mu);
  if (auto it = g_profile_results.find(key); it != g_profile_results.end()) return it->second;

  auto* factory = dds::DomainParticipantFactory::get_instance();
  // The default profiles ($FASTRTPS_DEFAULT_PROFILES_FILE, ./DEFAULT_FASTRTPS_PROFILES.xml) are
  // read at the first participant anyway; load them now so their errors are ours to report.
  static const ReturnCode_t defaults_rc = factory->load_profiles();
  if (defaults_rc != ReturnCode_t::RETCODE_OK) {
    const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE");
    return Error(ErrorCode::kInvalidArgument, "Fast DDS default profiles ($FASTRTPS_DEFAULT_PROFILES_FILE = '",
                 env ? env : "",
                 "' or ./DEFAULT_FASTRTPS_PROFILES.xml) failed to load: ", return_code_text(defaults_rc()));
  }

  Status result;
  const ReturnCode_t rc = factory->load_XML_profiles_file(path);
  if (rc != ReturnCode_t::RETCODE_OK) {
    std::string note;
    if (!g_first_loaded.empty())
      note = str("; profiles were already loaded from '", g_first_loaded,
                 "' in this process and profile names are process-wide, so a second file defining them is rejected");
    result =
        Error(ErrorCode::kInvalidArgument, "DDS profile file '", path,
              "' is malformed or defines invalid or duplicate profiles (Fast DDS rejected it: ", return_code_text(rc()),
              "; its log lines above say where)", note);
  } else {
    result = check_expected_profiles(path);
    if (result.ok() && g_first_loaded.empty()) g_first_loaded = path;
  }
  g_profile_results[key] = result;
  return result;
}

Expected<std::optional<int>> profile_domain_id(const std::string& path) {
  std::error_code ec;
  std::string key = std::filesystem::weakly_canonical(path, ec).string();
  if (ec) key = path;
  {
    std::lock_guard<std::mutex> lock(g_profiles_mu);
    auto it = g_profile_results.find(key);
    if (it == g_profile_results.end() || !it->second.ok())
      return Error(ErrorCode::kInternal, "DDS profile file '", path, "' is not loaded");
  }
  // Only the participant profile's own element counts: the text from its profile_name to its
  // closing tag (Fast DDS fills domainId = 0 for a profile that sets none).
  std::ifstream in(path);
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string text = buf.str();
  const std::size_t name_at = text.find(str("\"", kParticipantProfile, "\""));
  if (name_at == std::string::npos) return std::optional<int>{};
  const std::size_t end_at = text.find("</participant>", name_at);
  const std::size_t dom_at = text.find("<domainId>", name_at);
  if (dom_at == std::string::npos || (end_at != std::string::npos && dom_at > end_at)) return std::optional<int>{};
  eprosima::fastrtps::ParticipantAttributes pa;
  if (xml::XMLProfileManager::fillParticipantAttributes(std::string(kParticipantProfile), pa, false) !=
      xml::XMLP_ret::XML_OK)
    return Error(ErrorCode::kNotFound, "DDS profile file '", path, "' lacks the participant profile '",
                 kParticipantProfile, "'");
  if (pa.domainId > static_cast<std::uint32_t>(kMaxDomainId))
    return InvalidArgument("DDS profile file '", path, "': participant profile '", kParticipantProfile, "' <domainId> ",
                           pa.domainId, " is outside [0, ", kMaxDomainId, "]");
  return std::optional<int>{static_cast<int>(pa.domainId)};
}

namespace {

QosSummary summarize(const eprosima::fastrtps::TopicAttributes& topic, bool reliable, bool transient_local) {
  QosSummary s;
  s.reliable = reliable;
  s.transient_local = transient_local;
  s.keep_all = topic.historyQos.kind == dds::KEEP_ALL_HISTORY_QOS;
  s.history_depth = topic.historyQos.depth;
  return s;
}

}  // namespace

Expected<QosSummary> writer_profile_qos(QosClass qos) {
  eprosima::fastrtps::PublisherAttributes a;
  if (xml::XMLProfileManager::fillPublisherAttributes(writer_profile_name(qos), a, false) != xml::XMLP_ret::XML_OK)
    return Error(ErrorCode::kNotFound, "no data_writer profile '", writer_profile_name(qos), "' is loaded");
  QosSummary s = summarize(a.topic, a.qos.m_reliability.kind == dds::RELIABLE_RELIABILITY_QOS,
                           a.qos.m_durability.kind == dds::TRANSIENT_LOCAL_DURABILITY_QOS);
  s.heartbeat_period_s = a.times.heartbeatPeriod.to_ns() * 1e-9;
  return s;
}

Expected<QosSummary> reader_profile_qos(QosClass qos) {
  eprosima::fastrtps::SubscriberAttributes a;
  if (xml::XMLProfileManager::fillSubscriberAttributes(reader_profile_name(qos), a, false) != xml::XMLP_ret::XML_OK)
    return Error(ErrorCode::kNotFound, "no data_reader profile '", reader_profile_name(qos), "' is loaded");
  return summarize(a.topic, a.qos.m_reliability.kind == dds::RELIABLE_RELIABILITY_QOS,
                   a.qos.m_durability.kind == dds::TRANSIENT_LOCAL_DURABILITY_QOS);
}

// ---------------------------------------------------------------- participant

Participant::Impl::~Impl() {
  if (participant == nullptr) return;
  // The shared-memory files this process uses, taken while the participant still holds them.
  const std::set<std::string> shm = shm_files_used_by(static_cast<int>(::getpid()));
  participant->delete_contained_entities();
  dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  // Fast DDS leaves a port behind when a SIGKILLed peer pinned its reference count or its
  // watchdog marked it unhealthy; remove what no process uses any more (tn/transport/shm_files.hpp).
  remove_unused_shm_files(shm);
}

Expected<dds::Topic*> Participant::Impl::topic(const detail::EndpointSpec& spec, QosClass* qos_out) {
  if (spec.topic.empty()) return InvalidArgument("DDS topic name is empty");
  const auto known = find_topic(spec.topic);
  if (known && known->type_name != spec.type_name)
    return InvalidArgument("topic ", spec.topic, " carries ", known->type_name, ", not ", spec.type_name);
  if (spec.qos) {
    *qos_out = *spec.qos;
  } else if (known) {
    *qos_out = known->qos;
  } else {
    return InvalidArgument("topic ", spec.topic,
                           " is not a threadneedle topic (tn/transport/topics.hpp): give its QoS class");
  }

  std::lock_guard<std::mutex> lock(mu);
  if (auto it = topics.find(spec.topic); it != topics.end()) {
    if (it->second->get_type_name() != spec.type_name)
      return InvalidArgument("topic ", spec.topic, " already exists with type ", it->second->get_type_name(), ", not ",
                             spec.type_name);
    return it->second;
  }
  if (participant->find_type(spec.type_name).empty()) {
    dds::TypeSupport type(spec.make_type());
    const auto rc = type.register_type(participant);
    if (rc != ReturnCode_t::RETCODE_OK)
      return Error(ErrorCode::kInternal, "topic ", spec.topic, ": registering type ", spec.type_name,
                   " failed: ", return_code_text(rc()));
  }
  dds::Topic* t = participant->create_topic(spec.topic, spec.type_name, dds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) return Error(ErrorCode::kInternal, "topic ", spec.topic, ": create_topic failed");
  topics.emplace(spec.topic, t);
  return t;
}

Expected<Participant> Participant::create(const ParticipantOptions& options) {
  auto file = resolve_profile_file(options.profile_file);
  if (!file) return file.status();
  TN_RETURN_IF_ERROR(load_profile_file(*file));
  auto domain = resolve_domain_id(options.domain_id, *file);
  if (!domain) return domain.status();
  register_type_objects();

  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos qos;
  auto rc = factory->get_participant_qos_from_profile(std::string(kParticipantProfile), qos);
  if (rc != ReturnCode_t::RETCODE_OK)
    return Error(ErrorCode::kNotFound, "DDS profile file '", *file, "': participant profile '", kParticipantProfile,
                 "' unusable: ", return_code_text(rc()));
  if (!options.name.empty()) qos.name(options.name);
  std::string identity;
  TN_RETURN_IF_ERROR(apply_security(qos, *file, options, &identity));
  // $TN_DDS_PARTICIPANT_ID: a fixed participant id (its ports) instead of the first free one. `tn fly`
  // gives a restarted daemon a fresh one, so it does not reuse the shared-memory ports of the
  // instance that was killed (peers keep those marked as dead for a while).
  if (const char* pid_env = std::getenv("TN_DDS_PARTICIPANT_ID"); pid_env && *pid_env) {
    char* end = nullptr;
    const long id = std::strtol(pid_env, &end, 10);
    if (!end || *end != '\0' || id < 0 || id > 119)
      return InvalidArgument("$TN_DDS_PARTICIPANT_ID = '", pid_env, "' is not a participant id in [0, 119]");
    qos.wire_protocol().participant_id = static_cast<std::int32_t>(id);
  }

  auto impl = std::make_shared<Impl>();
  impl->domain_id = *domain;
  impl->profile_file = *file;
  impl->participant = factory->create_participant(static_cast<dds::DomainId_t>(*domain), qos);
  if (impl->participant == nullptr) {
    eprosima::fastdds::dds::Log::Flush();  // Fast DDS logs asynchronously: its reason first
    return Error(ErrorCode::kFailed, "creating the DDS participant (domain ", *domain, ", profile file '", *file,
                 identity.empty() ? "" : "', DDS Security identity '", identity,
                 "') failed; see the Fast DDS log above");
  }
  impl->publisher = impl->participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  impl->subscriber = impl->participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (impl->publisher == nullptr || impl->subscriber == nullptr)
    return Error(ErrorCode::kFailed, "creating the DDS publisher/subscriber (domain ", *domain, ") failed");
  log::debug("DDS participant on domain ", *domain, " with profiles from ", *file);
  return Participant(std::move(impl));
}

int Participant::domain_id() const { return impl_->domain_id; }
const std::string& Participant::profile_file() const { return impl_->profile_file; }

}  // namespace tn::transport

// Fast DDS 2.9.1 as packaged by Debian deletes its internal StatisticsWriterImpl through a pointer
// of another size whenever a DataWriter is deleted, so AddressSanitizer reports
// new-delete-type-mismatch inside libfastrtps and aborts. Binaries built with ASan that link
// tn::transport switch that one check off by default ($ASAN_OPTIONS still overrides it).
extern "C" __attribute__((weak, used)) const char* __asan_default_options() { return "new_delete_type_mismatch=0"; }
