// `tn record`: every tn/ topic on the bus into one MCAP file (tn::record writer, tn::transport spy
// for discovery and raw capture), and `tn record info` / `tn record repair` for the files.
//   tn record FILE.mcap [--topics a,b] [--compression zstd|lz4|none] [--chunk-mib M] [--chunk-max-s S]
//             [--zstd-level L] [--duration-s D] [--queue-mib Q] [--profile F] [--domain D] [--quiet]
//   tn record info FILE.mcap [--verify]
//   tn record repair IN.mcap OUT.mcap [--compression C]
// The file: one channel per topic (message encoding "cdr": the serialized bytes as on the wire),
// schema "omgidl" with the IDL of its type (embedded from idl/ at build time), channel metadata
// dds.type / dds.reliability / dds.durability / tn.qos_class; log time = this recorder's system
// clock when the sample arrived [ns], publish time = the writer's DDS source timestamp [ns],
// sequence = the writer's DDS sequence number (low 32 bits). Chunks are closed when full or
// --chunk-max-s after their first message, so a crash loses at most that much.
// Exit: 0 ok, 1 recording failed (write error, nothing recorded), 2 bad input.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "args.hpp"
#include "command.hpp"
#include "tn/core/clock.hpp"
#include "tn/core/json_write.hpp"
#include "tn/record/info.hpp"
#include "tn/record/reader.hpp"
#include "tn/record/writer.hpp"
#include "tn/transport/schemas.hpp"
#include "tn/transport/shutdown.hpp"
#include "tn/transport/spy.hpp"
#include "tn/transport/topics.hpp"

namespace {

using tn::cli::kExitBadInput;
using tn::cli::kExitFailed;
using tn::cli::kExitOk;
namespace tt = tn::transport;
namespace spy = tn::transport::spy;
namespace rec = tn::record;

constexpr const char* kHelp =
    "usage: tn record FILE.mcap [options]       record the bus (every tn/ topic) until Ctrl-C / SIGTERM\n"
    "       tn record info FILE.mcap [--verify] duration, channels, counts, rates, compression\n"
    "       tn record repair IN.mcap OUT.mcap   rewrite the complete chunks of an unfinished recording\n"
    "\n"
    "Joins the DDS domain like `tn spy`, opens a raw reader for every topic whose writers it discovers\n"
    "(topics appearing later are added when they appear) and writes the samples, as serialized on the\n"
    "wire, to FILE.mcap: message encoding cdr, schema encoding omgidl with the IDL of each type.\n"
    "Foxglove (or `mcap`) opens the file; `tn replay` and tn-driver's replay backend play it back.\n"
    "\n"
    "options:\n"
    "  --topics a,b,...      record only these topics (default: every topic starting with tn/)\n"
    "  --compression C       chunk compression: zstd (default), lz4, none\n"
    "  --zstd-level L        zstd level, [1, 19] (default 3)\n"
    "  --chunk-mib M         close a chunk at M MiB of records, [0.0625, 1024] (default 4)\n"
    "  --chunk-max-s S       ... or S s (wall) after its first message, [0.05, 3600] (default 1):\n"
    "                        a crash loses at most that much\n"
    "  --duration-s D        stop after D s (wall), (0, 1e6] (default: until a signal)\n"
    "  --queue-mib Q         samples waiting for the writer, at most Q MiB, [1, 65536] (default 256);\n"
    "                        beyond it samples are dropped and counted\n"
    "  --profile FILE        DDS profiles (default $TN_DDS_PROFILE or config/dds/threadneedle.xml)\n"
    "  --domain D            DDS domain (default $TN_DDS_DOMAIN, else the profile's <domainId>, else 73)\n"
    "  --quiet               no progress line (one per second on stderr otherwise)\n"
    "  --verify              (info) also stream the whole file: every chunk decompressed and CRC-checked,\n"
    "                        payload bytes per channel counted, counts compared with the summary\n"
    "\n"
    "At the end one line on stdout: RECORD {\"file\": ..., \"messages\": N, \"bytes\": B, ...}.\n"
    "exit: 0 ok, 1 the recording failed (a write error, or nothing was recorded), 2 bad input\n";

int bad_input(const std::string& what, const tn::Status& s) {
  std::fprintf(stderr, "tn record%s: %s\n", what.c_str(), s.message().c_str());
  return kExitBadInput;
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

double rss_mib() {
  std::ifstream in("/proc/self/statm");
  long pages_total = 0, pages_rss = 0;
  in >> pages_total >> pages_rss;
  return static_cast<double>(pages_rss) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

// ---------------------------------------------------------------- the recorder

/// One sample waiting for the writer thread.
struct Item {
  std::uint16_t channel = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0, publish_time = 0;
  std::vector<std::uint8_t> bytes;
};

/// DDS callbacks push, the writer thread pops; buffers are recycled so the steady state allocates
/// nothing. Log times are taken under the lock, so they rise in file order.
class Queue {
 public:
  explicit Queue(std::uint64_t max_bytes) : max_bytes_(max_bytes) {}

  void push(std::uint16_t channel, spy::RawSample& s) {
    tn::SystemClock clock;
    std::lock_guard<std::mutex> lock(mu_);
    const std::size_t n = s.bytes.size();
    if (queued_bytes_ + n > max_bytes_) {
      ++dropped_[channel];
      return;
    }
    Item it;
    it.channel = channel;
    it.sequence = static_cast<std::uint32_t>(s.sequence);
    it.log_time = static_cast<std::uint64_t>(clock.now());
    it.publish_time = static_cast<std::uint64_t>(s.source_stamp_ns);
    it.bytes.swap(s.bytes);  // the sample's buffer goes with the item ...
    if (!free_.empty()) {    // ... and a recycled one becomes the next scratch buffer
      s.bytes.swap(free_.back());
      free_bytes_ -= s.bytes.capacity();
      free_.pop_back();
    }
    queued_bytes_ += n;
    peak_bytes_ = std::max(peak_bytes_, queued_bytes_);
    items_.push_back(std::move(it));
    cv_.notify_one();
  }
  /// Waits up to `timeout_s` for items; moves them all into `out`.
  void pop_all(std::deque<Item>& out, double timeout_s) {
    std::unique_lock<std::mutex> lock(mu_);
    if (items_.empty()) cv_.wait_for(lock, std::chrono::duration<double>(timeout_s));
    out.swap(items_);
    for (const auto& it : out) queued_bytes_ -= it.bytes.size();
  }
  void recycle(std::vector<std::uint8_t>&& b) {
    std::lock_guard<std::mutex> lock(mu_);
    // Keep at most 32 buffers and 16 MiB of them; a rare huge one is freed.
    if (free_.size() >= 32 || free_bytes_ + b.capacity() > (16u << 20)) return;
    b.clear();
    free_bytes_ += b.capacity();
    free_.push_back(std::move(b));
  }
  std::map<std::uint16_t, std::uint64_t> dropped() const {
    std::lock_guard<std::mutex> lock(mu_);
    return dropped_;
  }
  std::uint64_t peak_bytes() const {
    std::lock_guard<std::mutex> lock(mu_);
    return peak_bytes_;
  }

 private:
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Item> items_;
  std::vector<std::vector<std::uint8_t>> free_;
  std::uint64_t max_bytes_, queued_bytes_ = 0, peak_bytes_ = 0, free_bytes_ = 0;
  std::map<std::uint16_t, std::uint64_t> dropped_;
};

struct Recording {
  std::unique_ptr<rec::Writer> writer;
  std::mutex writer_mu;  // the writer thread and the main thread (adding channels)
  tn::Status write_error;
  double chunk_max_s = 1.0;
  std::atomic<bool> done{false};
};

void writer_loop(Recording& r, Queue& q) {
  std::deque<Item> batch;
  auto chunk_since = std::chrono::steady_clock::now();
  bool chunk_open = false;
  for (;;) {
    const bool finishing = r.done.load();
    q.pop_all(batch, 0.05);
    {
      std::lock_guard<std::mutex> lock(r.writer_mu);
      for (Item& it : batch) {
        if (r.write_error.ok()) {
          if (!chunk_open) {
            chunk_open = true;
            chunk_since = std::chrono::steady_clock::now();
          }
          r.write_error = r.writer->write(
              {it.channel, it.sequence, it.log_time, it.publish_time, it.bytes.data(), it.bytes.size()});
          if (r.writer->stats().open_chunk_messages == 0) chunk_open = false;  // it filled and was written
        }
        q.recycle(std::move(it.bytes));
      }
      if (chunk_open && r.write_error.ok() &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - chunk_since).count() >= r.chunk_max_s) {
        r.write_error = r.writer->flush_chunk();
        chunk_open = false;
      }
    }
    batch.clear();
    if (finishing) return;  // the last pop after done was set took everything
  }
}

struct Channel {
  std::string topic, type;
  std::uint16_t id = 0;
  std::unique_ptr<spy::TopicReader> reader;
};

int run_capture(const tn::cli::Args& args, const std::string& path) {
  rec::WriterOptions wo;
  if (args.has("compression")) {
    auto c = rec::parse_compression(args.get("compression"));
    if (!c) return bad_input("", c.status());
    wo.compression = *c;
  }
  auto level = args.integer("zstd-level", 3);
  auto chunk_mib = args.number("chunk-mib", 4.0);
  auto chunk_max_s = args.number("chunk-max-s", 1.0);
  auto duration_s = args.number("duration-s", 0.0);
  auto queue_mib = args.number("queue-mib", 256.0);
  auto domain = args.integer("domain", -1);
  for (const tn::Status* s : {&level.status(), &chunk_mib.status(), &chunk_max_s.status(), &duration_s.status(),
                              &queue_mib.status(), &domain.status()})
    if (!s->ok()) return bad_input("", *s);
  if (!(*chunk_mib >= 0.0625 && *chunk_mib <= 1024))
    return bad_input("", tn::InvalidArgument("--chunk-mib ", *chunk_mib, " is outside [0.0625, 1024] MiB"));
  if (!(*chunk_max_s >= 0.05 && *chunk_max_s <= 3600))
    return bad_input("", tn::InvalidArgument("--chunk-max-s ", *chunk_max_s, " is outside [0.05, 3600] s"));
  if (args.has("duration-s") && !(*duration_s > 0 && *duration_s <= 1e6))
    return bad_input("", tn::InvalidArgument("--duration-s ", *duration_s, " is outside (0, 1e6] s"));
  if (!(*queue_mib >= 1 && *queue_mib <= 65536))
    return bad_input("", tn::InvalidArgument("--queue-mib ", *queue_mib, " is outside [1, 65536] MiB"));
  wo.zstd_level = *level;
  wo.chunk_size = static_cast<std::uint64_t>(*chunk_mib * 1024 * 1024);
  wo.library = "threadneedle tn record (tn::record)";
  if (auto s = wo.validate(); !s.ok()) return bad_input("", s);
  std::set<std::string> only;
  if (args.has("topics")) {
    for (const auto& t : split_list(args.get("topics"))) {
      if (t.find_first_of(" \t\n") != std::string::npos)
        return bad_input("", tn::InvalidArgument("--topics: '", t, "' is not a topic name"));
      only.insert(t);
    }
    if (only.empty()) return bad_input("", tn::InvalidArgument("--topics is empty"));
  }
  const bool quiet = args.has("quiet");

  auto stop = tt::ShutdownFlag::install();
  if (!stop) return bad_input("", stop.status());
  spy::SpyOptions so;
  so.participant.profile_file = args.get("profile");
  so.participant.domain_id = *domain;
  so.participant.name = "tn-record";
  so.participant.identity = "tn-spy";  // DDS Security: it only reads
  auto s = spy::Spy::create(so);
  if (!s) return bad_input("", s.status());

  Recording r;
  r.chunk_max_s = *chunk_max_s;
  {
    auto w = rec::Writer::open(path, wo);
    if (!w) return bad_input("", w.status());
    r.writer = std::move(*w);
  }
  char host[256] = {0};
  ::gethostname(host, sizeof(host) - 1);
  const tn::TimeNs started = tn::SystemClock().now();
  {
    std::map<std::string, std::string> md = {{"recorder", "tn record"},
                                             {"dds.domain", std::to_string((*s)->domain_id())},
                                             {"dds.profile", (*s)->profile_file()},
                                             {"host", host},
                                             {"start_time_ns", std::to_string(started)},
                                             {"topics", only.empty() ? "tn/*" : args.get("topics")},
                                             {"log_time", "recorder system clock at arrival [ns]"},
                                             {"publish_time", "writer DDS source timestamp [ns]"},
                                             {"sequence", "writer DDS sequence number (low 32 bits)"}};
    if (auto st = r.writer->add_metadata("threadneedle", md); !st.ok()) return bad_input("", st);
  }
  Queue q(static_cast<std::uint64_t>(*queue_mib * 1024 * 1024));
  std::thread writer_thread([&] { writer_loop(r, q); });
  std::fprintf(stderr, "tn record: recording to %s (domain %d, profile %s, %s, chunks of %.3g MiB or %.3g s)\n",
               path.c_str(), (*s)->domain_id(), (*s)->profile_file().c_str(),
               std::string(rec::display_name(wo.compression)).c_str(), *chunk_mib, *chunk_max_s);
  std::fflush(stderr);

  std::map<std::string, Channel> channels;  // by topic
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  double last_print = 0;
  std::uint64_t last_msgs = 0, last_bytes = 0;
  std::string why = "signal";
  int exit_code = kExitOk;
  while (!(*stop)->wait_for(0.1)) {
    if (args.has("duration-s") && elapsed() >= *duration_s) {
      why = "duration";
      break;
    }
    {
      std::lock_guard<std::mutex> lock(r.writer_mu);
      if (!r.write_error.ok()) {
        why = "write error";
        break;
      }
    }
    // Topics that have writers and no reader yet.
    const spy::Graph g = (*s)->graph();
    for (const spy::TopicSummary& t : g.topics()) {
      if (t.writers == 0 || channels.count(t.name)) continue;
      if (only.empty() ? t.name.rfind("tn/", 0) != 0 : !only.count(t.name)) continue;
      Channel ch;
      ch.topic = t.name;
      ch.type = t.types.empty() ? std::string() : t.types.front();
      if (t.types.size() > 1)
        std::fprintf(stderr, "tn record: topic %s has writers of %zu types; recording %s\n", t.name.c_str(),
                     t.types.size(), ch.type.c_str());
      // The reader will be reliable if every writer is, transient local if every writer is (Spy::read_raw).
      bool reliable = true, transient = true;
      for (const auto& e : g.endpoints)
        if (e.writer && e.topic == t.name) {
          reliable = reliable && e.reliable;
          transient = transient && e.transient_local;
        }
      std::map<std::string, std::string> md = {
          {"dds.type", ch.type},
          {"dds.reliability", reliable ? "reliable" : "best-effort"},
          {"dds.durability", transient ? "transient-local" : "volatile"},
          {"dds.qos", tn::str(reliable ? "reliable" : "best-effort", " ", transient ? "transient-local" : "volatile")}};
      const auto known = tt::find_topic(t.name);
      if (known) md["tn.qos_class"] = tt::to_string(known->qos);
      const tt::IdlSchema* schema = tt::find_idl_schema(ch.type);
      {
        std::lock_guard<std::mutex> lock(r.writer_mu);
        std::uint16_t schema_id = 0;
        if (schema) {
          auto sid = r.writer->add_schema(std::string(schema->type_name), std::string(tt::kSchemaEncoding),
                                          std::string(schema->idl));
          if (!sid) {
            r.write_error = sid.status();
            break;
          }
          schema_id = *sid;
        }
        auto cid = r.writer->add_channel(schema_id, t.name, std::string(tt::kMessageEncoding), md);
        if (!cid) {
          r.write_error = cid.status();
          break;
        }
        ch.id = *cid;
      }
      spy::RawReadOptions ro;
      // Reader history (each slot grows to the largest sample it held): deep for events, shallow for
      // the big latest-state samples (maps), whose writers keep only the last one anyway.
      ro.depth = !known ? 16 : known->qos == tt::QosClass::kEvent ? 64 : known->qos == tt::QosClass::kState ? 4 : 16;
      const std::uint16_t id = ch.id;
      Queue* queue = &q;
      auto reader = (*s)->read_raw(t.name, ro, [queue, id](spy::RawSample& smp) { queue->push(id, smp); });
      if (!reader) {
        std::fprintf(stderr, "tn record: %s: %s (not recorded)\n", t.name.c_str(), reader.status().message().c_str());
      } else {
        ch.reader = std::move(*reader);
        if (!quiet)
          std::fprintf(stderr, "tn record: + %s (%s%s, %s)\n", t.name.c_str(), ch.type.c_str(),
                       schema ? "" : ", no IDL known: recorded without a schema", ch.reader->qos_text().c_str());
      }
      channels.emplace(t.name, std::move(ch));
    }
    if (!quiet && elapsed() - last_print >= 1.0) {
      rec::Writer::Stats st;
      {
        std::lock_guard<std::mutex> lock(r.writer_mu);
        st = r.writer->stats();
      }
      std::uint64_t dropped = 0, lost = 0;
      for (const auto& [c, n] : q.dropped()) dropped += n;
      for (const auto& [t, c] : channels)
        if (c.reader) lost += c.reader->lost();
      const double dt = elapsed() - last_print;
      std::fprintf(
          stderr,
          "tn record: %7.1f s  %9llu msgs (%6.0f/s)  %9.2f MB written (%6.2f MB/s)  %2zu topics  dropped %llu  "
          "lost %llu  rss %.1f MiB\n",
          elapsed(), static_cast<unsigned long long>(st.messages), static_cast<double>(st.messages - last_msgs) / dt,
          static_cast<double>(st.file_bytes) / 1e6, static_cast<double>(st.file_bytes - last_bytes) / 1e6 / dt,
          channels.size(), static_cast<unsigned long long>(dropped), static_cast<unsigned long long>(lost), rss_mib());
      std::fflush(stderr);
      last_print = elapsed();
      last_msgs = st.messages;
      last_bytes = st.file_bytes;
    }
  }
  if ((*stop)->requested()) why = tn::str("signal ", (*stop)->signal());
  // Stop the readers (no callback runs after this), let the writer drain the queue, finish the file.
  std::map<std::string, std::uint64_t> lost;
  for (auto& [t, c] : channels) {
    if (c.reader) lost[t] = c.reader->lost();
    c.reader.reset();
  }
  r.done = true;
  writer_thread.join();
  const rec::Writer::Stats st = r.writer->stats();
  tn::Status closed = r.writer->close();
  if (!r.write_error.ok()) closed = r.write_error;
  const auto dropped = q.dropped();
  std::uint64_t dropped_total = 0, lost_total = 0;
  std::ostringstream js;
  js << "{\"file\": " << tn::json::quote(path) << ", \"messages\": " << st.messages
     << ", \"bytes\": " << r.writer->stats().file_bytes << ", \"payload_bytes\": " << st.message_bytes
     << ", \"chunks\": " << r.writer->stats().chunks << ", \"duration_s\": " << elapsed()
     << ", \"stop\": " << tn::json::quote(why) << ", \"queue_peak_bytes\": " << q.peak_bytes()
     << ", \"rss_mib\": " << rss_mib() << ", \"topics\": {";
  bool first = true;
  for (const auto& [t, c] : channels) {
    auto n = st.channel_messages.find(c.id);
    js << (first ? "" : ", ") << tn::json::quote(t) << ": " << (n == st.channel_messages.end() ? 0 : n->second);
    first = false;
  }
  js << "}, \"dropped\": {";
  first = true;
  for (const auto& [t, c] : channels) {
    auto d = dropped.find(c.id);
    if (d == dropped.end()) continue;
    dropped_total += d->second;
    js << (first ? "" : ", ") << tn::json::quote(t) << ": " << d->second;
    first = false;
  }
  js << "}, \"lost\": {";
  first = true;
  for (const auto& [t, n] : lost) {
    if (n == 0) continue;
    lost_total += n;
    js << (first ? "" : ", ") << tn::json::quote(t) << ": " << n;
    first = false;
  }
  js << "}";
  std::vector<std::string> never;
  for (const auto& t : only)
    if (!channels.count(t)) never.push_back(t);
  js << ", \"never_seen\": [";
  for (std::size_t i = 0; i < never.size(); ++i) js << (i ? ", " : "") << tn::json::quote(never[i]);
  js << "], \"ok\": " << (closed.ok() ? "true" : "false") << "}";
  for (const auto& t : never)
    std::fprintf(stderr, "tn record: warning: --topics %s: no writer of it was ever seen (not recorded)\n", t.c_str());
  if (!closed.ok()) {
    std::fprintf(stderr, "tn record: %s\n", closed.message().c_str());
    exit_code = kExitFailed;
  } else if (st.messages == 0) {
    std::fprintf(stderr,
                 "tn record: nothing recorded (no writer of a%s topic on domain %d); %s is a valid empty file\n",
                 only.empty() ? " tn/" : " selected", (*s)->domain_id(), path.c_str());
    exit_code = kExitFailed;
  }
  std::fprintf(stderr, "tn record: %s: %llu messages, %.2f MB, %zu topics, stopped by %s; dropped %llu, lost %llu\n",
               path.c_str(), static_cast<unsigned long long>(st.messages),
               static_cast<double>(r.writer->stats().file_bytes) / 1e6, channels.size(), why.c_str(),
               static_cast<unsigned long long>(dropped_total), static_cast<unsigned long long>(lost_total));
  std::printf("RECORD %s\n", js.str().c_str());
  std::fflush(stdout);
  return exit_code;
}

// ---------------------------------------------------------------- info, repair

int run_info(const tn::cli::Args& args, const std::string& path) {
  auto fi = rec::describe(path, args.has("verify"));
  if (!fi) {
    std::string msg = fi.status().message();
    if (msg.find("no trailing magic") != std::string::npos || msg.find("no footer") != std::string::npos)
      msg += " (`tn record repair " + path + " OUT.mcap` rewrites its complete chunks into a finished file)";
    std::fprintf(stderr, "tn record info: %s\n", msg.c_str());
    return kExitBadInput;
  }
  std::fputs(rec::to_text(*fi).c_str(), stdout);
  return kExitOk;
}

int run_repair(const tn::cli::Args& args, const std::string& in, const std::string& out) {
  rec::WriterOptions wo;
  if (args.has("compression")) {
    auto c = rec::parse_compression(args.get("compression"));
    if (!c) return bad_input(" repair", c.status());
    wo.compression = *c;
  }
  wo.library = "threadneedle tn record repair (tn::record)";
  if (in == out) return bad_input(" repair", tn::InvalidArgument("IN and OUT are the same file '", in, "'"));
  auto r = rec::Reader::open(in);
  if (!r) return bad_input(" repair", r.status());
  auto w = rec::Writer::open(out, wo);
  if (!w) return bad_input(" repair", w.status());
  std::map<std::uint16_t, std::uint16_t> schema_map, channel_map;
  std::size_t metadata_done = 0;
  rec::MessageView m;
  std::uint64_t n = 0;
  tn::Status stopped;
  for (;;) {
    auto more = (*r)->next(m);
    // Metadata records met so far, in order.
    for (; metadata_done < (*r)->metadata().size(); ++metadata_done) {
      const auto& md = (*r)->metadata()[metadata_done];
      if (auto st = (*w)->add_metadata(md.name, md.values); !st.ok()) return bad_input(" repair", st);
    }
    if (!more) {
      stopped = more.status();
      break;
    }
    if (!*more) break;
    auto cm = channel_map.find(m.channel_id);
    if (cm == channel_map.end()) {
      const rec::Channel* c = (*r)->channel(m.channel_id);
      std::uint16_t sid = 0;
      if (c->schema_id != 0) {
        auto sm = schema_map.find(c->schema_id);
        if (sm == schema_map.end()) {
          const rec::Schema* sc = (*r)->schema(c->schema_id);
          auto id = (*w)->add_schema(sc->name, sc->encoding, sc->data);
          if (!id) return bad_input(" repair", id.status());
          sm = schema_map.emplace(c->schema_id, *id).first;
        }
        sid = sm->second;
      }
      auto id = (*w)->add_channel(sid, c->topic, c->message_encoding, c->metadata);
      if (!id) return bad_input(" repair", id.status());
      cm = channel_map.emplace(m.channel_id, *id).first;
    }
    rec::MessageView o = m;
    o.channel_id = cm->second;
    if (auto st = (*w)->write(o); !st.ok()) return bad_input(" repair", st);
    ++n;
  }
  if (auto st = (*w)->close(); !st.ok()) return bad_input(" repair", st);
  const bool truncated = (*r)->truncated_at().has_value();
  if (!stopped.ok() && !truncated) {
    std::fprintf(stderr, "tn record repair: %s (the %llu messages before it are in %s)\n", stopped.message().c_str(),
                 static_cast<unsigned long long>(n), out.c_str());
    return kExitBadInput;
  }
  std::fprintf(stderr, "tn record repair: %s: %llu messages in %llu chunks%s -> %s (finished, indexed)\n", in.c_str(),
               static_cast<unsigned long long>(n), static_cast<unsigned long long>((*r)->chunks_read()),
               truncated ? tn::str(" (truncated at byte ", *(*r)->truncated_at(), "; the rest is lost)").c_str()
                         : ((*r)->data_end_seen() ? " (the file was complete)" : " (it had no summary)"),
               out.c_str());
  return kExitOk;
}

int run_record(int argc, char** argv) {
  if (argc >= 2 &&
      (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h" || std::string(argv[1]) == "help")) {
    std::fputs(kHelp, stdout);
    return kExitOk;
  }
  const std::string sub = argc >= 2 ? argv[1] : "";
  if (sub == "info") {
    auto args = tn::cli::Args::parse(argc - 1, argv + 1, {}, {"verify", "help"});
    if (!args) return bad_input(" info", args.status());
    if (args->positional().size() != 1)
      return bad_input(" info", tn::InvalidArgument("usage: tn record info FILE.mcap [--verify]"));
    return run_info(*args, args->positional()[0]);
  }
  if (sub == "repair") {
    auto args = tn::cli::Args::parse(argc - 1, argv + 1, {"compression"}, {"help"});
    if (!args) return bad_input(" repair", args.status());
    if (args->positional().size() != 2)
      return bad_input(" repair", tn::InvalidArgument("usage: tn record repair IN.mcap OUT.mcap [--compression C]"));
    return run_repair(*args, args->positional()[0], args->positional()[1]);
  }
  auto args = tn::cli::Args::parse(argc, argv,
                                   {"topics", "compression", "zstd-level", "chunk-mib", "chunk-max-s", "duration-s",
                                    "queue-mib", "profile", "domain"},
                                   {"quiet", "help"});
  if (!args) return bad_input("", args.status());
  if (args->has("help")) {
    std::fputs(kHelp, stdout);
    return kExitOk;
  }
  if (args->positional().size() != 1)
    return bad_input("", tn::InvalidArgument("give one output file: tn record FILE.mcap [options] (see --help)"));
  return run_capture(*args, args->positional()[0]);
}

}  // namespace

TN_COMMAND(record, "record the bus (every tn/ topic) to an MCAP file; info / repair a recording", run_record);
