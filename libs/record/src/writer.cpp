#include "tn/record/writer.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>
#include <vector>

#include "bytes.hpp"
#include "compress.hpp"
#include "tn/core/log.hpp"

namespace tn::record {

using namespace detail;

Status WriterOptions::validate() const {
  if (chunk_size < (4u << 10) || chunk_size > (1ull << 30))
    return InvalidArgument("chunk size ", chunk_size, " B is outside [4 KiB, 1 GiB]");
  if (zstd_level < 1 || zstd_level > 19) return InvalidArgument("zstd level ", zstd_level, " is outside [1, 19]");
  return Status::Ok();
}

struct Writer::Impl {
  std::string path;
  WriterOptions opt;
  int fd = -1;
  bool closed = false;
  Status failed;  // the first write error; every later call returns it

  std::uint64_t offset = 0;    // bytes written to the file
  std::uint32_t data_crc = 0;  // CRC of every byte written (data section, magic included)

  std::vector<Schema> schemas;    // by id - 1
  std::vector<Channel> channels;  // by id
  std::vector<MetadataIndex> metadata_indexes;

  // The open chunk.
  Bytes chunk;
  std::uint64_t chunk_start = std::numeric_limits<std::uint64_t>::max(), chunk_end = 0;
  std::uint64_t chunk_messages = 0;
  std::vector<std::vector<std::pair<std::uint64_t, std::uint64_t>>> index;  // per channel: (log_time, offset)

  Bytes compressed, out;
  Codec codec;
  std::vector<ChunkIndex> chunk_indexes;
  Statistics st;
  Stats stats;

  Status write_out(const Bytes& b) { return write_raw(b.data(), b.size()); }
  Status write_raw(const std::uint8_t* p, std::size_t n) {
    TN_RETURN_IF_ERROR(failed);
    data_crc = crc32(p, n, data_crc);
    std::size_t done = 0;
    while (done < n) {
      const ssize_t w = ::write(fd, p + done, n - done);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) {
        failed = Error(ErrorCode::kIo, path, ": write failed at byte ", offset + done, ": ",
                       w < 0 ? std::strerror(errno) : "no progress");
        return failed;
      }
      done += static_cast<std::size_t>(w);
    }
    offset += n;
    stats.file_bytes = offset;
    return Status::Ok();
  }

  static void schema_record(Bytes& b, const Schema& s) {
    const auto at = begin_record(b, static_cast<std::uint8_t>(Op::kSchema));
    put_u16(b, s.id);
    put_string(b, s.name);
    put_string(b, s.encoding);
    put_string(b, s.data);
    end_record(b, at);
  }
  static void channel_record(Bytes& b, const Channel& c) {
    const auto at = begin_record(b, static_cast<std::uint8_t>(Op::kChannel));
    put_u16(b, c.id);
    put_u16(b, c.schema_id);
    put_string(b, c.topic);
    put_string(b, c.message_encoding);
    put_string_map(b, c.metadata);
    end_record(b, at);
  }

  Status flush() {
    TN_RETURN_IF_ERROR(failed);
    if (chunk.empty()) return Status::Ok();
    const std::uint32_t crc = crc32(chunk.data(), chunk.size());
    TN_RETURN_IF_ERROR(codec.compress(opt.compression, opt.zstd_level, chunk.data(), chunk.size(), compressed));
    const std::string comp(stored_name(opt.compression));
    const std::uint64_t start = chunk_messages ? chunk_start : 0, end = chunk_messages ? chunk_end : 0;
    ChunkIndex ci;
    ci.message_start_time = start;
    ci.message_end_time = end;
    ci.chunk_start_offset = offset;
    ci.compression = comp;
    ci.compressed_size = compressed.size();
    ci.uncompressed_size = chunk.size();
    // Chunk record, then the message indexes, written in one go.
    out.clear();
    const auto at = begin_record(out, static_cast<std::uint8_t>(Op::kChunk));
    put_u64(out, start);
    put_u64(out, end);
    put_u64(out, chunk.size());
    put_u32(out, crc);
    put_string(out, comp);
    put_u64(out, compressed.size());
    patch_u64(out, at, out.size() - at - 8 + compressed.size());
    const std::size_t head = out.size();
    ci.chunk_length = head + compressed.size();
    Bytes mi;
    for (std::size_t c = 0; c < index.size(); ++c) {
      if (index[c].empty()) continue;
      ci.message_index_offsets[static_cast<std::uint16_t>(c)] = offset + ci.chunk_length + mi.size();
      const auto mat = begin_record(mi, static_cast<std::uint8_t>(Op::kMessageIndex));
      put_u16(mi, static_cast<std::uint16_t>(c));
      put_u32(mi, static_cast<std::uint32_t>(index[c].size() * 16));
      for (const auto& [t, o] : index[c]) {
        put_u64(mi, t);
        put_u64(mi, o);
      }
      end_record(mi, mat);
      index[c].clear();
    }
    ci.message_index_length = mi.size();
    TN_RETURN_IF_ERROR(write_raw(out.data(), head));
    TN_RETURN_IF_ERROR(write_out(compressed));
    TN_RETURN_IF_ERROR(write_out(mi));
    chunk_indexes.push_back(std::move(ci));
    ++st.chunk_count;
    ++stats.chunks;
    stats.uncompressed_bytes += chunk.size();
    chunk.clear();
    if (chunk.capacity() > 4 * opt.chunk_size) chunk.shrink_to_fit();  // after one huge message
    chunk_start = std::numeric_limits<std::uint64_t>::max();
    chunk_end = 0;
    chunk_messages = 0;
    stats.open_chunk_bytes = 0;
    stats.open_chunk_messages = 0;
    return Status::Ok();
  }

  Status finish() {
    if (closed) return failed;
    closed = true;
    Status s = flush();
    if (s.ok()) {
      Bytes b;
      const auto at = begin_record(b, static_cast<std::uint8_t>(Op::kDataEnd));
      put_u32(b, data_crc);  // every byte before this record
      end_record(b, at);
      s = write_out(b);
    }
    if (s.ok()) s = write_summary();
    if (s.ok() && ::fdatasync(fd) != 0 && errno != EINVAL && errno != EROFS)
      s = Error(ErrorCode::kIo, path, ": fdatasync failed: ", std::strerror(errno));
    if (::close(fd) != 0 && s.ok()) s = Error(ErrorCode::kIo, path, ": close failed: ", std::strerror(errno));
    fd = -1;
    if (!s.ok() && failed.ok()) failed = s;
    return s;
  }

  Status write_summary() {
    Bytes b;
    const std::uint64_t summary_start = offset;
    struct Group {
      std::uint8_t op;
      std::uint64_t start, length;
    };
    std::vector<Group> groups;
    auto group = [&](Op op, auto&& body) {
      const std::size_t before = b.size();
      body();
      if (b.size() > before)
        groups.push_back({static_cast<std::uint8_t>(op), summary_start + before, b.size() - before});
    };
    group(Op::kSchema, [&] {
      for (const auto& s : schemas) schema_record(b, s);
    });
    group(Op::kChannel, [&] {
      for (const auto& c : channels) channel_record(b, c);
    });
    group(Op::kStatistics, [&] {
      const auto at = begin_record(b, static_cast<std::uint8_t>(Op::kStatistics));
      put_u64(b, st.message_count);
      put_u16(b, static_cast<std::uint16_t>(schemas.size()));
      put_u32(b, static_cast<std::uint32_t>(channels.size()));
      put_u32(b, 0);  // attachments
      put_u32(b, static_cast<std::uint32_t>(metadata_indexes.size()));
      put_u32(b, st.chunk_count);
      put_u64(b, st.message_count ? st.message_start_time : 0);
      put_u64(b, st.message_end_time);
      put_u16_u64_map(b, st.channel_message_counts);
      end_record(b, at);
    });
    group(Op::kChunkIndex, [&] {
      for (const auto& ci : chunk_indexes) {
        const auto at = begin_record(b, static_cast<std::uint8_t>(Op::kChunkIndex));
        put_u64(b, ci.message_start_time);
        put_u64(b, ci.message_end_time);
        put_u64(b, ci.chunk_start_offset);
        put_u64(b, ci.chunk_length);
        put_u16_u64_map(b, ci.message_index_offsets);
        put_u64(b, ci.message_index_length);
        put_string(b, ci.compression);
        put_u64(b, ci.compressed_size);
        put_u64(b, ci.uncompressed_size);
        end_record(b, at);
      }
    });
    group(Op::kMetadataIndex, [&] {
      for (const auto& mi : metadata_indexes) {
        const auto at = begin_record(b, static_cast<std::uint8_t>(Op::kMetadataIndex));
        put_u64(b, mi.offset);
        put_u64(b, mi.length);
        put_string(b, mi.name);
        end_record(b, at);
      }
    });
    const std::uint64_t summary_offset_start = summary_start + b.size();
    for (const auto& g : groups) {
      const auto at = begin_record(b, static_cast<std::uint8_t>(Op::kSummaryOffset));
      put_u8(b, g.op);
      put_u64(b, g.start);
      put_u64(b, g.length);
      end_record(b, at);
    }
    // Footer: the summary CRC covers the summary sections and the footer up to its CRC field.
    put_u8(b, static_cast<std::uint8_t>(Op::kFooter));
    put_u64(b, 20);
    put_u64(b, summary_start);
    put_u64(b, summary_offset_start);
    put_u32(b, crc32(b.data(), b.size()));
    put_bytes(b, kMagic.data(), kMagic.size());
    return write_out(b);
  }
};

Expected<std::unique_ptr<Writer>> Writer::open(const std::string& path, const WriterOptions& options) {
  TN_RETURN_IF_ERROR(options.validate());
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->opt = options;
  impl->fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (impl->fd < 0) return Error(ErrorCode::kIo, "cannot create '", path, "': ", std::strerror(errno));
  impl->chunk.reserve(options.chunk_size + (64u << 10));
  Bytes b;
  put_bytes(b, kMagic.data(), kMagic.size());
  const auto at = begin_record(b, static_cast<std::uint8_t>(Op::kHeader));
  put_string(b, options.profile);
  put_string(b, options.library);
  end_record(b, at);
  if (auto s = impl->write_out(b); !s.ok()) {
    ::close(impl->fd);
    return s;
  }
  return std::unique_ptr<Writer>(new Writer(std::move(impl)));
}

Writer::Writer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Writer::~Writer() {
  if (impl_ && !impl_->closed) {
    if (auto s = impl_->finish(); !s.ok()) log::error("record: ", s.message());
  }
}

Expected<std::uint16_t> Writer::add_schema(const std::string& name, const std::string& encoding,
                                           const std::string& data) {
  TN_RETURN_IF_ERROR(impl_->failed);
  if (impl_->closed) return Error(ErrorCode::kFailed, impl_->path, ": add_schema after close");
  for (const auto& s : impl_->schemas)
    if (s.name == name && s.encoding == encoding && s.data == data) return s.id;
  if (impl_->schemas.size() >= 65535) return Error(ErrorCode::kFailed, impl_->path, ": too many schemas (65535)");
  Schema s{static_cast<std::uint16_t>(impl_->schemas.size() + 1), name, encoding, data};
  Impl::schema_record(impl_->chunk, s);
  impl_->schemas.push_back(std::move(s));
  impl_->stats.open_chunk_bytes = impl_->chunk.size();
  return impl_->schemas.back().id;
}

Expected<std::uint16_t> Writer::add_channel(std::uint16_t schema_id, const std::string& topic,
                                            const std::string& message_encoding,
                                            const std::map<std::string, std::string>& metadata) {
  TN_RETURN_IF_ERROR(impl_->failed);
  if (impl_->closed) return Error(ErrorCode::kFailed, impl_->path, ": add_channel after close");
  if (schema_id > impl_->schemas.size())
    return InvalidArgument(impl_->path, ": channel '", topic, "' refers to schema ", schema_id,
                           ", which was not added");
  if (impl_->channels.size() >= 65535) return Error(ErrorCode::kFailed, impl_->path, ": too many channels (65535)");
  Channel c{static_cast<std::uint16_t>(impl_->channels.size()), schema_id, topic, message_encoding, metadata};
  Impl::channel_record(impl_->chunk, c);
  impl_->channels.push_back(std::move(c));
  impl_->index.emplace_back();
  impl_->stats.open_chunk_bytes = impl_->chunk.size();
  return impl_->channels.back().id;
}

Status Writer::add_metadata(const std::string& name, const std::map<std::string, std::string>& values) {
  TN_RETURN_IF_ERROR(impl_->failed);
  if (impl_->closed) return Error(ErrorCode::kFailed, impl_->path, ": add_metadata after close");
  // Metadata records sit between chunks: close the open one first so it stays in order.
  TN_RETURN_IF_ERROR(impl_->flush());
  Bytes b;
  const auto at = begin_record(b, static_cast<std::uint8_t>(Op::kMetadata));
  put_string(b, name);
  put_string_map(b, values);
  end_record(b, at);
  impl_->metadata_indexes.push_back({impl_->offset, b.size(), name});
  return impl_->write_out(b);
}

Status Writer::write(const MessageView& m) {
  Impl& d = *impl_;
  TN_RETURN_IF_ERROR(d.failed);
  if (d.closed) return Error(ErrorCode::kFailed, d.path, ": write after close");
  if (m.channel_id >= d.channels.size())
    return InvalidArgument(d.path, ": message on channel ", m.channel_id, ", which was not added");
  d.index[m.channel_id].emplace_back(m.log_time, d.chunk.size());
  const auto at = begin_record(d.chunk, static_cast<std::uint8_t>(Op::kMessage));
  put_u16(d.chunk, m.channel_id);
  put_u32(d.chunk, m.sequence);
  put_u64(d.chunk, m.log_time);
  put_u64(d.chunk, m.publish_time);
  put_bytes(d.chunk, m.data, m.size);
  end_record(d.chunk, at);
  d.chunk_start = std::min(d.chunk_start, m.log_time);
  d.chunk_end = std::max(d.chunk_end, m.log_time);
  ++d.chunk_messages;
  if (d.st.message_count == 0 || m.log_time < d.st.message_start_time) d.st.message_start_time = m.log_time;
  d.st.message_end_time = std::max(d.st.message_end_time, m.log_time);
  ++d.st.message_count;
  ++d.st.channel_message_counts[m.channel_id];
  ++d.stats.messages;
  ++d.stats.channel_messages[m.channel_id];
  d.stats.message_bytes += m.size;
  d.stats.open_chunk_bytes = d.chunk.size();
  d.stats.open_chunk_messages = d.chunk_messages;
  if (d.chunk.size() >= d.opt.chunk_size) return d.flush();
  return Status::Ok();
}

Status Writer::flush_chunk() {
  if (impl_->closed) return impl_->failed;
  return impl_->flush();
}

Status Writer::close() { return impl_->finish(); }

const Writer::Stats& Writer::stats() const { return impl_->stats; }
const std::string& Writer::path() const { return impl_->path; }
const Channel* Writer::channel(std::uint16_t id) const {
  return id < impl_->channels.size() ? &impl_->channels[id] : nullptr;
}

}  // namespace tn::record
