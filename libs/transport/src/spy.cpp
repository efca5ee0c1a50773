// tn::transport::spy — builtin-discovery listener, dynamic-type readers and a YAML renderer for
// DynamicData (Fast DDS 2.9 DynamicTypes). See tn/transport/spy.hpp.
#include "tn/transport/spy.hpp"

#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastrtps/types/DynamicData.h>
#include <fastrtps/types/DynamicDataFactory.h>
#include <fastrtps/types/DynamicPubSubType.h>
#include <fastrtps/types/DynamicType.h>
#include <fastrtps/types/DynamicTypeMember.h>
#include <fastrtps/types/MemberDescriptor.h>
#include <fastrtps/types/TypeDescriptor.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "internal.hpp"
#include "raw_type.hpp"
#include "tn/core/json_write.hpp"
#include "tn/transport/msgs.hpp"
#include "tn/transport/shm_files.hpp"

namespace tn::transport::spy {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
namespace types = eprosima::fastrtps::types;

// ---------------------------------------------------------------- graph

std::string EndpointInfo::qos_text() const {
  return str(reliable ? "reliable" : "best-effort", " ", transient_local ? "transient-local" : "volatile");
}

std::vector<TopicSummary> Graph::topics() const {
  std::map<std::string, TopicSummary> by_name;
  for (const auto& e : endpoints) {
    TopicSummary& t = by_name[e.topic];
    t.name = e.topic;
    if (std::find(t.types.begin(), t.types.end(), e.type) == t.types.end()) t.types.push_back(e.type);
    std::string& qos = e.writer ? t.writer_qos : t.reader_qos;
    const std::string q = e.qos_text();
    qos = qos.empty() || qos == q ? q : "mixed";
    ++(e.writer ? t.writers : t.readers);
  }
  std::vector<TopicSummary> out;
  for (auto& [name, t] : by_name) out.push_back(std::move(t));
  return out;
}

std::string Graph::to_text() const {
  std::ostringstream os;
  os << "participants: " << participants.size() << "\n";
  for (const auto& p : participants) {
    os << "  " << (p.name.empty() ? "(unnamed)" : p.name) << "  guid " << p.guid_prefix;
    if (!p.locators.empty()) {
      os << "  at";
      for (const auto& l : p.locators) os << " " << l;
    }
    os << "\n";
  }
  const auto ts = topics();
  std::size_t wt = 5, wy = 4;
  for (const auto& t : ts) {
    wt = std::max(wt, t.name.size());
    std::string ty;
    for (const auto& y : t.types) ty += (ty.empty() ? "" : "|") + y;
    wy = std::max(wy, ty.size());
  }
  os << "topics: " << ts.size() << "\n";
  auto pad = [](std::string s, std::size_t w) {
    s.resize(std::max(s.size(), w), ' ');
    return s;
  };
  os << "  " << pad("TOPIC", wt) << "  " << pad("TYPE", wy) << "  W  R  WRITER QOS / READER QOS\n";
  for (const auto& t : ts) {
    std::string ty;
    for (const auto& y : t.types) ty += (ty.empty() ? "" : "|") + y;
    os << "  " << pad(t.name, wt) << "  " << pad(ty, wy) << "  " << pad(std::to_string(t.writers), 2) << " "
       << pad(std::to_string(t.readers), 2) << " " << (t.writer_qos.empty() ? "-" : t.writer_qos) << " / "
       << (t.reader_qos.empty() ? "-" : t.reader_qos) << (t.types.size() > 1 ? "  (TYPE CONFLICT)" : "") << "\n";
  }
  return os.str();
}

// ---------------------------------------------------------------- rates

RateStats rate_stats(const std::vector<TimeNs>& arrivals_ns, const std::vector<std::size_t>& bytes, double window_s) {
  RateStats s;
  s.samples = static_cast<int>(arrivals_ns.size());
  double total_bytes = 0;
  for (std::size_t b : bytes) total_bytes += static_cast<double>(b);
  if (!bytes.empty()) s.mean_bytes = total_bytes / static_cast<double>(bytes.size());
  if (arrivals_ns.size() >= 2) {
    s.span_s = ns_to_s(arrivals_ns.back() - arrivals_ns.front());
    const std::size_t n = arrivals_ns.size() - 1;
    double sum = 0, sum2 = 0;
    s.min_period_s = 1e300;
    for (std::size_t i = 1; i < arrivals_ns.size(); ++i) {
      const double d = ns_to_s(arrivals_ns[i] - arrivals_ns[i - 1]);
      sum += d;
      sum2 += d * d;
      s.min_period_s = std::min(s.min_period_s, d);
      s.max_period_s = std::max(s.max_period_s, d);
    }
    s.mean_period_s = sum / static_cast<double>(n);
    s.jitter_s = std::sqrt(std::max(0.0, sum2 / static_cast<double>(n) - s.mean_period_s * s.mean_period_s));
    if (s.span_s > 0) s.rate_hz = static_cast<double>(n) / s.span_s;
  }
  const double w = window_s > 0 ? window_s : s.span_s;
  if (w > 0) s.bandwidth_Bps = total_bytes / w;
  return s;
}

// ---------------------------------------------------------------- YAML rendering of DynamicData

namespace {

std::string guid_text(const rtps::GUID_t& g) {
  std::ostringstream os;
  os << g;
  return os.str();
}
std::string prefix_text(const rtps::GuidPrefix_t& p) {
  std::ostringstream os;
  os << p;
  return os.str();
}

/// Follows typedefs to the underlying type.
types::DynamicType_ptr resolve(types::DynamicType_ptr t) {
  for (int i = 0; i < 16 && t && t->get_kind() == types::TK_ALIAS; ++i) t = t->get_descriptor()->get_base_type();
  return t;
}

bool is_scalar_kind(types::TypeKind k) {
  switch (k) {
    case types::TK_BOOLEAN:
    case types::TK_BYTE:
    case types::TK_INT16:
    case types::TK_INT32:
    case types::TK_INT64:
    case types::TK_UINT16:
    case types::TK_UINT32:
    case types::TK_UINT64:
    case types::TK_FLOAT32:
    case types::TK_FLOAT64:
    case types::TK_FLOAT128:
    case types::TK_CHAR8:
    case types::TK_CHAR16:
    case types::TK_STRING8:
    case types::TK_STRING16:
    case types::TK_ENUM:
      return true;
    default:
      return false;
  }
}

template <typename T>
std::string shortest(T v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  std::string s(buf, r.ptr);
  // YAML reads "1e+20" and "3" fine as numbers; keep integral doubles recognisable as floats.
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

/// A YAML double-quoted scalar: JSON's escapes are valid YAML (tn/core/json_write.hpp).
std::string quote(const std::string& s) { return tn::json::quote(s); }

/// A scalar value `id` of `data` (a struct member id or a collection index) as YAML text.
std::string scalar_text(types::DynamicData* data, types::MemberId id, types::TypeKind kind) {
  using RC = types::ReturnCode_t;
  const RC ok = RC::RETCODE_OK;
  switch (kind) {
    case types::TK_BOOLEAN: {
      bool v = false;
      return data->get_bool_value(v, id) == ok ? (v ? "true" : "false") : "~";
    }
    case types::TK_BYTE: {
      types::octet v = 0;
      return data->get_byte_value(v, id) == ok ? std::to_string(v) : "~";
    }
    case types::TK_INT16: {
      int16_t v = 0;
      return data->get_int16_value(v, id) == ok ? std::to_string(v) : "~";
    }
    case types::TK_INT32: {
      int32_t v = 0;
      return data->get_int32_value(v, id) == ok ? std::to_string(v) : "~";
    }
    case types::TK_INT64: {
      int64_t v = 0;
      return data->get_int64_value(v, id) == ok ? std::to_string(v) : "~";
    }
    case types::TK_UINT16: {
      uint16_t v = 0;
      return data->get_uint16_value(v, id) == ok ? std::to_string(v) : "~";
    }
    case types::TK_UINT32: {
      uint32_t v = 0;
      return data->get_uint32_value(v, id) == ok ? std::to_string(v) : "~";
    }
    case types::TK_UINT64: {
      uint64_t v = 0;
      return data->get_uint64_value(v, id) == ok ? std::to_string(v) : "~";
    }
    case types::TK_FLOAT32: {
      float v = 0;
      return data->get_float32_value(v, id) == ok ? shortest(v) : "~";
    }
    case types::TK_FLOAT64: {
      double v = 0;
      return data->get_float64_value(v, id) == ok ? shortest(v) : "~";
    }
    case types::TK_FLOAT128: {
      long double v = 0;
      return data->get_float128_value(v, id) == ok ? shortest(static_cast<double>(v)) : "~";
    }
    case types::TK_CHAR8: {
      char v = 0;
      return data->get_char8_value(v, id) == ok ? quote(std::string(1, v)) : "~";
    }
    case types::TK_CHAR16: {
      wchar_t v = 0;
      return data->get_char16_value(v, id) == ok ? std::to_string(static_cast<long>(v)) : "~";
    }
    case types::TK_STRING8: {
      std::string v;
      return data->get_string_value(v, id) == ok ? quote(v) : "~";
    }
    case types::TK_STRING16: {
      std::wstring v;
      if (data->get_wstring_value(v, id) != ok) return "~";
      std::string narrow;
      for (wchar_t c : v) narrow += c < 0x80 ? static_cast<char>(c) : '?';
      return quote(narrow);
    }
    case types::TK_ENUM: {
      std::string v;
      return data->get_enum_value(v, id) == ok ? v : "~";
    }
    default:
      return "~";
  }
}

/// A rendered value: one scalar/flow text, or block lines (relative indentation).
struct Node {
  bool block = false;
  std::string text;
  std::vector<std::string> lines;
};

class Renderer {
 public:
  explicit Renderer(int max_items) : max_items_(max_items) {}

  std::vector<std::string> render_struct(types::DynamicData* data, const types::DynamicType_ptr& type) {
    std::vector<std::string> lines;
    std::map<types::MemberId, types::DynamicTypeMember*> members;
    type->get_all_members(members);
    std::vector<types::DynamicTypeMember*> ordered;
    for (auto& [id, m] : members) ordered.push_back(m);
    std::sort(ordered.begin(), ordered.end(),
              [](auto* a, auto* b) { return a->get_descriptor()->get_index() < b->get_descriptor()->get_index(); });
    for (types::DynamicTypeMember* m : ordered) {
      const types::MemberDescriptor* d = m->get_descriptor();
      Node n = render(data, d->get_id(), resolve(d->get_type()));
      if (!n.block) {
        lines.push_back(d->get_name() + ": " + n.text);
      } else {
        lines.push_back(d->get_name() + ":");
        for (const auto& l : n.lines) lines.push_back("  " + l);
      }
    }
    return lines;
  }

 private:
  Node render(types::DynamicData* parent, types::MemberId id, const types::DynamicType_ptr& type) {
    Node n;
    if (!type) {
      n.text = "~  # type unknown";
      return n;
    }
    const types::TypeKind kind = type->get_kind();
    if (is_scalar_kind(kind)) {
      n.text = scalar_text(parent, id, kind);
      return n;
    }
    if (kind != types::TK_STRUCTURE && kind != types::TK_SEQUENCE && kind != types::TK_ARRAY) {
      char buf[64];
      std::snprintf(buf, sizeof(buf), "~  # kind 0x%02x not rendered", static_cast<unsigned>(kind));
      n.text = buf;
      return n;
    }
    types::DynamicData* child = parent->loan_value(id);
    if (child == nullptr) {
      n.text = "~  # not readable";
      return n;
    }
    if (kind == types::TK_STRUCTURE) {
      n.lines = render_struct(child, type);
      n.block = !n.lines.empty();
      if (!n.block) n.text = "{}";
    } else {
      render_collection(child, type, n);
    }
    parent->return_loaned_value(child);
    return n;
  }

  void render_collection(types::DynamicData* c, const types::DynamicType_ptr& type, Node& n) {
    const types::TypeDescriptor* td = type->get_descriptor();
    const types::DynamicType_ptr elem = resolve(td->get_element_type());
    std::vector<types::MemberId> ids;
    if (type->get_kind() == types::TK_SEQUENCE) {
      const uint32_t count = c->get_item_count();
      for (uint32_t i = 0; i < count; ++i) ids.push_back(i);
    } else {  // arrays: row-major positions through the bounds
      std::vector<uint32_t> bounds;
      for (uint32_t b = 0; b < td->get_bounds_size(); ++b) bounds.push_back(td->get_bounds(b));
      const uint32_t total = td->get_total_bounds();
      std::vector<uint32_t> pos(bounds.size(), 0);
      for (uint32_t i = 0; i < total; ++i) {
        uint32_t rem = i;
        for (std::size_t k = bounds.size(); k-- > 0;) {
          pos[k] = bounds[k] ? rem % bounds[k] : 0;
          rem = bounds[k] ? rem / bounds[k] : 0;
        }
        ids.push_back(c->get_array_index(pos));
      }
    }
    const std::size_t shown = std::min<std::size_t>(ids.size(), static_cast<std::size_t>(max_items_));
    const std::string cut =
        shown < ids.size() ? str("  # ", shown, " of ", ids.size(), " items shown (--max-items)") : std::string();
    if (!elem || is_scalar_kind(elem->get_kind()) || ids.empty()) {
      std::string t = "[";
      for (std::size_t i = 0; i < shown; ++i) {
        if (i) t += ", ";
        t += elem ? scalar_text(c, ids[i], elem->get_kind()) : "~";
      }
      n.text = t + "]" + cut;
      return;
    }
    n.block = true;
    for (std::size_t i = 0; i < shown; ++i) {
      Node e = render(c, ids[i], elem);
      if (!e.block) {
        n.lines.push_back("- " + e.text);
      } else {
        for (std::size_t k = 0; k < e.lines.size(); ++k) n.lines.push_back((k == 0 ? "- " : "  ") + e.lines[k]);
      }
    }
    if (!cut.empty()) n.lines.push_back(cut.substr(2));
  }

  int max_items_;
};

/// What a RawSizeType reader takes: the size of the serialized sample, nothing decoded.
struct SizeSample {
  std::size_t bytes = 0;
};

/// A type support that only measures samples (for rates of big messages: Fast DDS 2.9 decodes a
/// 300 KB point cloud into DynamicData far slower than it arrives). Matches by type name.
class RawSizeType final : public dds::TopicDataType {
 public:
  explicit RawSizeType(const std::string& name) {
    setName(name.c_str());
    m_typeSize = 1024;  // initial payload buffers; PREALLOCATED_WITH_REALLOC grows them
    m_isGetKeyDefined = false;
    auto_fill_type_object(false);
    auto_fill_type_information(false);
  }
  bool serialize(void*, rtps::SerializedPayload_t*) override { return false; }
  bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
    static_cast<SizeSample*>(data)->bytes = payload->length;
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void*) override {
    return [] { return 0u; };
  }
  void* createData() override { return new SizeSample(); }
  void deleteData(void* data) override { delete static_cast<SizeSample*>(data); }
  bool getKey(void*, rtps::InstanceHandle_t*, bool) override { return false; }
};

}  // namespace

// ---------------------------------------------------------------- spy

struct Spy::Impl : public dds::DomainParticipantListener {
  mutable std::mutex mu;
  mutable std::condition_variable cv;
  std::map<std::string, ParticipantInfo> participants;  // guid prefix → info
  std::map<std::string, EndpointInfo> endpoints;        // guid → info
  std::map<std::string, types::DynamicType_ptr> types;  // type name → built type
  std::chrono::steady_clock::time_point last_event = std::chrono::steady_clock::now();
  std::string own_prefix;

  dds::DomainParticipant* participant = nullptr;
  dds::Subscriber* subscriber = nullptr;
  int domain_id = 0;
  std::string profile_file;
  std::atomic<int> open_readers{0};

  ~Impl() override {
    if (participant == nullptr) return;
    const std::set<std::string> shm = shm_files_used_by(static_cast<int>(::getpid()));
    participant->set_listener(nullptr);
    participant->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
    remove_unused_shm_files(shm);  // what Fast DDS left that nobody uses (tn/transport/shm_files.hpp)
  }

  void touched() {
    last_event = std::chrono::steady_clock::now();
    cv.notify_all();
  }

  void on_participant_discovery(dds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    const std::string prefix = prefix_text(info.info.m_guid.guidPrefix);
    std::lock_guard<std::mutex> lock(mu);
    if (prefix == own_prefix) return;
    switch (info.status) {
      case rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT:
      case rtps::ParticipantDiscoveryInfo::CHANGED_QOS_PARTICIPANT: {
        ParticipantInfo p;
        p.guid_prefix = prefix;
        p.name = info.info.m_participantName.to_string();
        for (const auto& l : info.info.default_locators.unicast) {
          std::ostringstream os;
          os << l;
          p.locators.push_back(os.str());
        }
        participants[prefix] = std::move(p);
        break;
      }
      default:  // removed, dropped, ignored: forget it and its endpoints
        participants.erase(prefix);
        for (auto it = endpoints.begin(); it != endpoints.end();)
          it = it->second.participant == prefix ? endpoints.erase(it) : std::next(it);
    }
    touched();
  }

  template <typename ProxyData>
  void endpoint_event(const ProxyData& d, bool writer, bool alive) {
    const std::string guid = guid_text(d.guid());
    std::lock_guard<std::mutex> lock(mu);
    const std::string prefix = prefix_text(d.guid().guidPrefix);
    if (prefix == own_prefix) return;
    if (!alive) {
      endpoints.erase(guid);
    } else {
      EndpointInfo e;
      e.guid = guid;
      e.participant = prefix;
      e.topic = d.topicName().to_string();
      e.type = d.typeName().to_string();
      e.writer = writer;
      e.reliable = d.m_qos.m_reliability.kind == dds::RELIABLE_RELIABILITY_QOS;
      e.transient_local = d.m_qos.m_durability.kind == dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      e.has_type_object = d.has_type() || d.has_type_information();
      endpoints[guid] = std::move(e);
    }
    touched();
  }

  void on_publisher_discovery(dds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    endpoint_event(info.info, true,
                   info.status == rtps::WriterDiscoveryInfo::DISCOVERED_WRITER ||
                       info.status == rtps::WriterDiscoveryInfo::CHANGED_QOS_WRITER);
  }
  void on_subscriber_discovery(dds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    endpoint_event(info.info, false,
                   info.status == rtps::ReaderDiscoveryInfo::DISCOVERED_READER ||
                       info.status == rtps::ReaderDiscoveryInfo::CHANGED_QOS_READER);
  }
  void on_type_discovery(dds::DomainParticipant*, const rtps::SampleIdentity&, const eprosima::fastrtps::string_255&,
                         const types::TypeIdentifier*, const types::TypeObject*,
                         types::DynamicType_ptr dyn_type) override {
    if (!dyn_type) return;
    std::lock_guard<std::mutex> lock(mu);
    types.emplace(dyn_type->get_name(), dyn_type);
    touched();
  }
};

struct TopicReader::Impl : public dds::DataReaderListener {
  std::string topic, type_name;
  bool reliable = false, transient_local = false;
  dds::DomainParticipant* participant = nullptr;
  dds::Subscriber* subscriber = nullptr;
  dds::Topic* dds_topic = nullptr;
  dds::DataReader* reader = nullptr;
  types::DynamicType_ptr type;
  types::DynamicPubSubType* pubsub = nullptr;  // decode mode; owned by the participant's type registry
  types::DynamicData_ptr data;
  ReadOptions options;
  std::function<void(const Sample&)> on_sample;
  std::function<void(RawSample&)> on_raw;  // raw mode (read_raw)
  detail::RawBytes raw_scratch;
  RawSample raw_sample;
  std::mutex cb_mu;
  bool stopped = false;
  std::atomic<int>* open_counter = nullptr;
  std::atomic<std::uint64_t> lost{0};

  void on_sample_lost(dds::DataReader*, const dds::SampleLostStatus& status) override {
    if (status.total_count_change > 0) lost += static_cast<std::uint64_t>(status.total_count_change);
  }

  void on_data_available(dds::DataReader* r) override {
    std::lock_guard<std::mutex> lock(cb_mu);
    if (stopped) return;
    dds::SampleInfo info;
    if (on_raw) {
      while (r->take_next_sample(&raw_scratch, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        raw_sample.bytes.swap(raw_scratch.bytes);
        raw_sample.source_stamp_ns = static_cast<TimeNs>(info.source_timestamp.to_ns());
        raw_sample.sequence = static_cast<std::uint64_t>(info.sample_identity.sequence_number().to64long());
        on_raw(raw_sample);
        // Whatever vector the callback left there becomes the next scratch buffer.
        raw_scratch.bytes.swap(raw_sample.bytes);
      }
      return;
    }
    if (!options.decode) {
      SizeSample raw;
      while (r->take_next_sample(&raw, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        Sample s;
        s.receive_steady_ns = SteadyClock().now();
        s.source_stamp_ns = static_cast<TimeNs>(info.source_timestamp.to_ns());
        s.cdr_bytes = raw.bytes;
        on_sample(s);
      }
      return;
    }
    for (;;) {
      // A fresh DynamicData per sample: Fast DDS 2.9 deserializing into a reused one keeps the
      // old items of a sequence that arrives empty (caught by tests/ops).
      data = types::DynamicData_ptr(types::DynamicDataFactory::get_instance()->create_data(type));
      if (!data || r->take_next_sample(data.get(), &info) != ReturnCode_t::RETCODE_OK) break;
      if (!info.valid_data) continue;
      Sample s;
      s.receive_steady_ns = SteadyClock().now();
      s.source_stamp_ns = static_cast<TimeNs>(info.source_timestamp.to_ns());
      s.cdr_bytes = pubsub->getSerializedSizeProvider(data.get())();
      if (options.decode) {
        Renderer render(options.max_items);
        std::string yaml;
        for (const auto& l : render.render_struct(data.get(), type)) yaml += l + "\n";
        s.yaml = std::move(yaml);
      }
      on_sample(s);
    }
  }
};

TopicReader::TopicReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
TopicReader::~TopicReader() {
  {
    std::lock_guard<std::mutex> lock(impl_->cb_mu);
    impl_->stopped = true;
  }
  if (impl_->reader) {
    impl_->reader->set_listener(nullptr);
    impl_->subscriber->delete_datareader(impl_->reader);
  }
  if (impl_->dds_topic) impl_->participant->delete_topic(impl_->dds_topic);
  if (impl_->open_counter) --*impl_->open_counter;
}
const std::string& TopicReader::topic() const { return impl_->topic; }
const std::string& TopicReader::type_name() const { return impl_->type_name; }
std::string TopicReader::qos_text() const {
  return str(impl_->reliable ? "reliable" : "best-effort", " ",
             impl_->transient_local ? "transient-local" : "volatile");
}
bool TopicReader::reliable() const { return impl_->reliable; }
bool TopicReader::transient_local() const { return impl_->transient_local; }
std::uint64_t TopicReader::lost() const { return impl_->lost.load(); }

Spy::Spy(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Spy::~Spy() = default;
int Spy::domain_id() const { return impl_->domain_id; }
const std::string& Spy::profile_file() const { return impl_->profile_file; }

Expected<std::unique_ptr<Spy>> Spy::create(const SpyOptions& options) {
  auto file = resolve_profile_file(options.participant.profile_file);
  if (!file) return file.status();
  TN_RETURN_IF_ERROR(load_profile_file(*file));
  auto domain = resolve_domain_id(options.participant.domain_id, *file);
  if (!domain) return domain.status();
  // Nested user types of our own messages resolve from this registry (see spy.hpp).
  register_type_objects();

  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(std::string(kParticipantProfile), qos) != ReturnCode_t::RETCODE_OK)
    return Error(ErrorCode::kNotFound, "DDS profile file '", *file, "': participant profile '", kParticipantProfile,
                 "' unusable");
  qos.name(options.participant.name.empty() ? "tn-spy" : options.participant.name);
  {
    // DDS Security: the spy presents the read-only ground-station identity unless told otherwise.
    ParticipantOptions po = options.participant;
    if (po.identity.empty()) po.identity = "tn-spy";
    TN_RETURN_IF_ERROR(apply_security(qos, *file, po));
  }
  if (const char* servers = std::getenv("ROS_DISCOVERY_SERVER"); servers != nullptr && *servers != '\0') {
    auto& disc = qos.wire_protocol().builtin.discovery_config;
    eprosima::fastdds::rtps::RemoteServerList_t list;
    if (!eprosima::fastdds::rtps::load_environment_server_info(servers, list))
      return InvalidArgument(
          "$ROS_DISCOVERY_SERVER = '", servers,
          "' is not a list of discovery servers (e.g. \"192.168.1.10:11811\" or \"a:11811;b:11811\")");
    disc.discoveryProtocol = rtps::DiscoveryProtocol_t::SUPER_CLIENT;
    disc.m_DiscoveryServers = list;
  }

  auto impl = std::make_unique<Impl>();
  impl->domain_id = *domain;
  impl->profile_file = *file;
  // The listener must be there from creation: discovery starts at once. Fast DDS 2.9 delivers
  // discovery callbacks only with a non-empty mask; data callbacks stay with the readers' own
  // listeners (a participant taking data_on_readers would swallow them).
  dds::StatusMask mask = dds::StatusMask::all();
  mask >> dds::StatusMask::data_on_readers();
  mask >> dds::StatusMask::data_available();
  impl->participant = factory->create_participant(static_cast<dds::DomainId_t>(*domain), qos, impl.get(), mask);
  if (impl->participant == nullptr) {
    eprosima::fastdds::dds::Log::Flush();  // Fast DDS logs asynchronously: its reason first
    return Error(ErrorCode::kFailed, "creating the spy's DDS participant (domain ", *domain, ", profile file '", *file,
                 "') failed; see the Fast DDS log above");
  }
  {
    std::lock_guard<std::mutex> lock(impl->mu);
    impl->own_prefix = prefix_text(impl->participant->guid().guidPrefix);
    // Our own entry, if discovery reported it before we knew our prefix.
    impl->participants.erase(impl->own_prefix);
  }
  impl->subscriber = impl->participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (impl->subscriber == nullptr) return Error(ErrorCode::kFailed, "creating the spy's DDS subscriber failed");
  return std::unique_ptr<Spy>(new Spy(std::move(impl)));
}

void Spy::wait_discovery(double seconds) const {
  const auto start = std::chrono::steady_clock::now();
  const auto deadline =
      start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(seconds));
  std::unique_lock<std::mutex> lock(impl_->mu);
  while (std::chrono::steady_clock::now() < deadline) {
    const std::chrono::steady_clock::time_point tick =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(100);
    impl_->cv.wait_until(lock, std::min(deadline, tick));
    // Quiet for a second after the first participant showed up: discovery has settled.
    const auto now = std::chrono::steady_clock::now();
    if (!impl_->participants.empty() && now - impl_->last_event > std::chrono::seconds(1) &&
        now - start > std::chrono::milliseconds(500))
      return;
  }
}

Graph Spy::graph() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  Graph g;
  for (const auto& [k, p] : impl_->participants) g.participants.push_back(p);
  for (const auto& [k, e] : impl_->endpoints) g.endpoints.push_back(e);
  return g;
}

Expected<std::unique_ptr<TopicReader>> Spy::read(const std::string& topic, const ReadOptions& options,
                                                 std::function<void(const Sample&)> on_sample) {
  if (topic.empty()) return InvalidArgument("spy: empty topic name");
  if (!(options.discover_timeout_s > 0 && options.discover_timeout_s <= 1e6))
    return InvalidArgument("spy: discover timeout ", options.discover_timeout_s, " s is outside (0, 1e6]");
  if (options.max_items < 1 || options.max_items > 1000000)
    return InvalidArgument("spy: max_items ", options.max_items, " is outside [1, 1e6]");
  if (!on_sample) return InvalidArgument("spy: no sample callback");

  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                             std::chrono::duration<double>(options.discover_timeout_s));
  std::unique_lock<std::mutex> lock(impl_->mu);
  types::DynamicType_ptr type;
  std::string type_name;
  bool all_reliable = true, all_transient = true;
  int writers = 0, writers_with_type = 0;
  auto look = [&] {
    writers = writers_with_type = 0;
    all_reliable = all_transient = true;
    type = nullptr;
    for (const auto& [g, e] : impl_->endpoints) {
      if (!e.writer || e.topic != topic) continue;
      ++writers;
      if (e.has_type_object) ++writers_with_type;
      all_reliable = all_reliable && e.reliable;
      all_transient = all_transient && e.transient_local;
      if (!options.decode) {
        type_name = e.type;  // sizes and times only: any writer will do
      } else if (auto it = impl_->types.find(e.type); it != impl_->types.end()) {
        type = it->second;
        type_name = e.type;
      }
    }
    return options.decode ? type != nullptr : !type_name.empty();
  };
  while (!look()) {
    if (impl_->cv.wait_until(lock, deadline) == std::cv_status::timeout && !look()) {
      const std::string where = str(" (domain ", impl_->domain_id, ", profile ", impl_->profile_file, ")");
      if (writers == 0) {
        std::set<std::string> readers;
        for (const auto& [g, e] : impl_->endpoints)
          if (!e.writer && e.topic == topic) readers.insert(e.type);
        return Error(ErrorCode::kNotFound, "no writer of topic '", topic, "' discovered within ",
                     options.discover_timeout_s, " s", readers.empty() ? "" : " (only readers)", where);
      }
      if (writers_with_type == 0)
        return Error(
            ErrorCode::kNotFound, "the writers of topic '", topic,
            "' announce no TypeObject, so its type cannot be decoded (generate it with fastddsgen -typeobject)", where);
      return Error(ErrorCode::kFailed, "the TypeObject announced on topic '", topic,
                   "' could not be built into a dynamic type within ", options.discover_timeout_s,
                   " s (Fast DDS 2.9 needs nested user types registered locally)", where);
    }
  }
  lock.unlock();

  auto r = std::make_unique<TopicReader::Impl>();
  r->topic = topic;
  r->type_name = type_name;
  r->type = type;
  r->options = options;
  r->on_sample = std::move(on_sample);
  r->participant = impl_->participant;
  r->subscriber = impl_->subscriber;
  // Compatible with every writer seen: best effort unless all are reliable, transient local
  // (the latest state for a late joiner) only if all are.
  r->reliable = all_reliable;
  r->transient_local = all_transient && options.history;

  if (!options.decode) {
    if (impl_->participant->find_type(type_name).empty()) {
      dds::TypeSupport ts(new RawSizeType(type_name));
      if (ts.register_type(impl_->participant) != ReturnCode_t::RETCODE_OK)
        return Error(ErrorCode::kInternal, "topic ", topic, ": registering a size-only type ", type_name, " failed");
    }
  } else if (impl_->participant->find_type(type_name).empty()) {
    auto* pubsub = new types::DynamicPubSubType(type);
    // Otherwise the reader announces a TypeObject of its own and never matches (FASTDDS-NOTES.md).
    pubsub->auto_fill_type_object(false);
    pubsub->auto_fill_type_information(false);
    dds::TypeSupport ts(pubsub);
    if (ts.register_type(impl_->participant) != ReturnCode_t::RETCODE_OK)
      return Error(ErrorCode::kInternal, "topic ", topic, ": registering the dynamic type ", type_name, " failed");
  }
  dds::TypeSupport registered = impl_->participant->find_type(type_name);
  if (options.decode) {
    r->pubsub = dynamic_cast<types::DynamicPubSubType*>(registered.get());
    if (r->pubsub == nullptr)
      return Error(ErrorCode::kInternal, "topic ", topic, ": type ", type_name,
                   " is already registered by this spy for sizes only");
  } else if (dynamic_cast<RawSizeType*>(registered.get()) == nullptr) {
    return Error(ErrorCode::kInternal, "topic ", topic, ": type ", type_name,
                 " is already registered by this spy for decoding");
  }

  r->dds_topic = impl_->participant->create_topic(topic, type_name, dds::TOPIC_QOS_DEFAULT);
  if (r->dds_topic == nullptr)
    return Error(ErrorCode::kInternal, "topic ", topic, ": create_topic failed (already read by this spy?)");
  dds::DataReaderQos rq = dds::DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = r->reliable ? dds::RELIABLE_RELIABILITY_QOS : dds::BEST_EFFORT_RELIABILITY_QOS;
  rq.durability().kind = r->transient_local ? dds::TRANSIENT_LOCAL_DURABILITY_QOS : dds::VOLATILE_DURABILITY_QOS;
  rq.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  rq.history().depth = 64;
  rq.endpoint().history_memory_policy = rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  rq.data_sharing().off();
  r->reader = impl_->subscriber->create_datareader(r->dds_topic, rq, r.get(), dds::StatusMask::data_available());
  if (r->reader == nullptr) {
    impl_->participant->delete_topic(r->dds_topic);
    return Error(ErrorCode::kInternal, "topic ", topic, ": creating the dynamic-type reader failed");
  }
  r->open_counter = &impl_->open_readers;
  ++impl_->open_readers;
  return std::make_unique<TopicReader>(std::move(r));
}

Expected<std::unique_ptr<TopicReader>> Spy::read_raw(const std::string& topic, const RawReadOptions& options,
                                                     std::function<void(RawSample&)> on_sample) {
  if (topic.empty()) return InvalidArgument("spy: empty topic name");
  if (options.depth < 1 || options.depth > 10000)
    return InvalidArgument("spy: raw reader depth ", options.depth, " is outside [1, 10000]");
  if (!on_sample) return InvalidArgument("spy: no sample callback");
  std::string type_name;
  bool all_reliable = true, all_transient = true;
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    for (const auto& [g, e] : impl_->endpoints) {
      if (!e.writer || e.topic != topic) continue;
      if (type_name.empty()) type_name = e.type;
      all_reliable = all_reliable && e.reliable;
      all_transient = all_transient && e.transient_local;
    }
  }
  if (type_name.empty())
    return Error(ErrorCode::kNotFound, "no writer of topic '", topic, "' discovered (domain ", impl_->domain_id,
                 ", profile ", impl_->profile_file, ")");
  if (impl_->participant->find_type(type_name).empty()) {
    dds::TypeSupport ts(new detail::RawBytesType(type_name, false));
    if (ts.register_type(impl_->participant) != ReturnCode_t::RETCODE_OK)
      return Error(ErrorCode::kInternal, "topic ", topic, ": registering a raw type ", type_name, " failed");
  } else if (dynamic_cast<detail::RawBytesType*>(impl_->participant->find_type(type_name).get()) == nullptr) {
    return Error(ErrorCode::kInternal, "topic ", topic, ": type ", type_name,
                 " is already registered by this spy for decoding or sizes");
  }
  auto r = std::make_unique<TopicReader::Impl>();
  r->topic = topic;
  r->type_name = type_name;
  r->on_raw = std::move(on_sample);
  r->participant = impl_->participant;
  r->subscriber = impl_->subscriber;
  r->reliable = all_reliable;
  r->transient_local = all_transient && options.history;
  r->dds_topic = impl_->participant->create_topic(topic, type_name, dds::TOPIC_QOS_DEFAULT);
  if (r->dds_topic == nullptr)
    return Error(ErrorCode::kInternal, "topic ", topic, ": create_topic failed (already read by this spy?)");
  dds::DataReaderQos rq = dds::DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = r->reliable ? dds::RELIABLE_RELIABILITY_QOS : dds::BEST_EFFORT_RELIABILITY_QOS;
  rq.durability().kind = r->transient_local ? dds::TRANSIENT_LOCAL_DURABILITY_QOS : dds::VOLATILE_DURABILITY_QOS;
  rq.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  rq.history().depth = options.depth;
  rq.resource_limits().max_samples = options.depth;
  rq.resource_limits().max_instances = 1;
  rq.resource_limits().max_samples_per_instance = options.depth;
  rq.endpoint().history_memory_policy = rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  rq.data_sharing().off();
  r->reader = impl_->subscriber->create_datareader(r->dds_topic, rq, r.get(), dds::StatusMask::all());
  if (r->reader == nullptr) {
    impl_->participant->delete_topic(r->dds_topic);
    return Error(ErrorCode::kInternal, "topic ", topic, ": creating the raw reader failed");
  }
  r->open_counter = &impl_->open_readers;
  ++impl_->open_readers;
  return std::make_unique<TopicReader>(std::move(r));
}

}  // namespace tn::transport::spy
