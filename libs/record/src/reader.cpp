#include "tn/record/reader.hpp"

#include <cerrno>
#include <cstring>

#include "bytes.hpp"
#include "compress.hpp"

namespace tn::record {

using namespace detail;

namespace {

char hex_digit(unsigned v) { return static_cast<char>(v < 10 ? '0' + v : 'a' + v - 10); }
std::string hex32(std::uint32_t v) {
  std::string s = "0x";
  for (int i = 7; i >= 0; --i) s += hex_digit((v >> (4 * i)) & 0xF);
  return s;
}

/// Largest record body we accept: bounded by the file anyway; this only stops absurd lengths
/// from becoming allocations before that check.
constexpr std::uint64_t kMaxRecord = 1ull << 34;

// One Codec per thread: the reader is used from one thread at a time.
Codec& codec() {
  thread_local Codec c;
  return c;
}

/// A Schema or Channel record's fields, in file order (check p.ok() after).
Schema parse_schema(Parser& p) {
  Schema s;
  s.id = p.u16("id");
  s.name = p.string("name");
  s.encoding = p.string("encoding");
  s.data = p.string("data");
  return s;
}
Channel parse_channel(Parser& p) {
  Channel c;
  c.id = p.u16("id");
  c.schema_id = p.u16("schema_id");
  c.topic = p.string("topic");
  c.message_encoding = p.string("message_encoding");
  c.metadata = p.string_map("metadata");
  return c;
}

}  // namespace

Expected<std::unique_ptr<Reader>> Reader::open(const std::string& path) {
  std::unique_ptr<Reader> r(new Reader());
  r->path_ = path;
  r->f_ = std::fopen(path.c_str(), "rb");
  if (!r->f_) return Error(ErrorCode::kNotFound, "cannot open '", path, "': ", std::strerror(errno));
  if (std::fseek(r->f_, 0, SEEK_END) != 0) return Error(ErrorCode::kIo, path, ": cannot seek");
  const long size = std::ftell(r->f_);
  if (size < 0) return Error(ErrorCode::kIo, path, ": cannot tell its size");
  r->file_size_ = static_cast<std::uint64_t>(size);
  r->file_pos_ = r->file_size_;
  std::uint8_t magic[8];
  if (r->file_size_ < 8) return InvalidArgument(path, ": not an MCAP file (", r->file_size_, " bytes, no magic)");
  TN_RETURN_IF_ERROR(r->read_exact(0, magic, 8, "magic"));
  if (std::memcmp(magic, kMagic.data(), 8) != 0)
    return InvalidArgument(path, ": not an MCAP file (its first 8 bytes are not the MCAP magic 0x89 \"MCAP0\\r\\n\")");
  r->data_crc_ = crc32(magic, 8);
  r->offset_ = 8;
  // The Header must come first.
  std::uint8_t op = 0;
  std::uint64_t at = 0;
  auto got = r->read_record(op, r->record_, at);
  if (!got) return got.status();
  if (!*got) return InvalidArgument(path, ": byte 8: the file ends before its Header record");
  if (op != static_cast<std::uint8_t>(Op::kHeader))
    return r->fail(at, "the first record is " + op_name(op) + ", not a Header");
  Parser p(r->record_.data(), r->record_.size());
  r->profile_ = p.string("profile");
  r->library_ = p.string("library");
  if (!p.ok()) return r->fail(at, "Header: " + p.error());
  return r;
}

Reader::~Reader() {
  if (f_) std::fclose(f_);
}

Status Reader::fail(std::uint64_t at, const std::string& what) const {
  return InvalidArgument(path_, ": byte ", at, ": ", what);
}

Status Reader::read_exact(std::uint64_t at, void* dst, std::size_t n, const char* what) {
  if (at != file_pos_) {
    if (std::fseek(f_, static_cast<long>(at), SEEK_SET) != 0) return fail(at, std::string("cannot seek to ") + what);
    file_pos_ = at;
  }
  const std::size_t got = n ? std::fread(dst, 1, n, f_) : 0;
  file_pos_ += got;
  if (got != n) {
    if (std::ferror(f_)) return Error(ErrorCode::kIo, path_, ": byte ", at, ": read error in ", what);
    return fail(at, std::string(what) + " runs past the end of the file");
  }
  return Status::Ok();
}

Expected<bool> Reader::read_record(std::uint8_t& op, std::vector<std::uint8_t>& body, std::uint64_t& record_at) {
  record_at = offset_;
  if (offset_ == file_size_) return false;
  if (file_size_ - offset_ < 9) {
    truncated_at_ = offset_;
    return fail(offset_, str("truncated: the file ends inside a record header (", file_size_ - offset_,
                             " bytes left; the recorder was stopped without finishing the file?)"));
  }
  std::uint8_t head[9];
  TN_RETURN_IF_ERROR(read_exact(offset_, head, 9, "record header"));
  op = head[0];
  const std::uint64_t len = get_u64(head + 1);
  if (len > file_size_ - offset_ - 9) {
    truncated_at_ = offset_;
    return fail(offset_,
                str("truncated: ", op_name(op), " record of ", len, " bytes, but only ", file_size_ - offset_ - 9,
                    " bytes follow (the recorder was stopped without finishing "
                    "the file?)"));
  }
  if (len > kMaxRecord) return fail(offset_, str(op_name(op), " record of ", len, " bytes is implausibly large"));
  body.resize(static_cast<std::size_t>(len));
  TN_RETURN_IF_ERROR(read_exact(offset_ + 9, body.data(), body.size(), "record"));
  data_crc_ = crc32(head, 9, data_crc_);
  data_crc_ = crc32(body.data(), body.size(), data_crc_);
  offset_ += 9 + len;
  return true;
}

Status Reader::take_schema(const std::uint8_t* b, std::size_t n, std::uint64_t at) {
  Parser p(b, n);
  Schema s = parse_schema(p);
  if (!p.ok()) return fail(at, "Schema: " + p.error());
  if (s.id == 0) return Status::Ok();  // invalid by the spec: ignored
  if (auto it = schemas_.find(s.id); it != schemas_.end()) {
    if (it->second.name != s.name || it->second.encoding != s.encoding || it->second.data != s.data)
      return fail(at, str("Schema ", s.id, " differs from an earlier Schema with the same id"));
    return Status::Ok();
  }
  schemas_.emplace(s.id, std::move(s));
  return Status::Ok();
}

Status Reader::take_channel(const std::uint8_t* b, std::size_t n, std::uint64_t at) {
  Parser p(b, n);
  Channel c = parse_channel(p);
  if (!p.ok()) return fail(at, "Channel: " + p.error());
  if (c.schema_id != 0 && !schemas_.count(c.schema_id))
    return fail(at,
                str("Channel ", c.id, " ('", c.topic, "') refers to schema ", c.schema_id, ", not defined before it"));
  if (auto it = channels_.find(c.id); it != channels_.end()) {
    if (it->second.topic != c.topic || it->second.schema_id != c.schema_id ||
        it->second.message_encoding != c.message_encoding || it->second.metadata != c.metadata)
      return fail(at, str("Channel ", c.id, " differs from an earlier Channel with the same id"));
    return Status::Ok();
  }
  channels_.emplace(c.id, std::move(c));
  return Status::Ok();
}

Status Reader::load_chunk(const std::vector<std::uint8_t>& body, std::uint64_t record_at) {
  Parser p(body.data(), body.size());
  p.u64("message_start_time");
  p.u64("message_end_time");
  const std::uint64_t usize = p.u64("uncompressed_size");
  const std::uint32_t ucrc = p.u32("uncompressed_crc");
  const std::string comp = p.string("compression");
  std::size_t n = 0;
  const std::uint8_t* data = p.block64("records", n);
  if (!p.ok()) return fail(record_at, "Chunk: " + p.error());
  if (usize > kMaxRecord) return fail(record_at, str("Chunk: uncompressed_size ", usize, " is implausibly large"));
  if (auto s = codec().decompress(comp, data, n, usize, chunk_); !s.ok())
    return fail(record_at, "Chunk: " + s.message());
  if (ucrc != 0) {
    const std::uint32_t c = crc32(chunk_.data(), chunk_.size());
    if (c != ucrc)
      return fail(record_at, "Chunk: uncompressed CRC " + hex32(ucrc) + ", computed " + hex32(c) + " (corrupt chunk)");
  }
  chunk_pos_ = 0;
  chunk_at_ = record_at;
  in_chunk_ = true;
  ++chunks_read_;
  return Status::Ok();
}

Expected<bool> Reader::next(MessageView& out) {
  for (;;) {
    if (in_chunk_) {
      while (chunk_pos_ < chunk_.size()) {
        const std::size_t left = chunk_.size() - chunk_pos_;
        if (left < 9) return fail(chunk_at_, str("Chunk: a record header at chunk byte ", chunk_pos_, " is cut off"));
        const std::uint8_t op = chunk_[chunk_pos_];
        const std::uint64_t len = get_u64(&chunk_[chunk_pos_ + 1]);
        if (len > left - 9)
          return fail(chunk_at_, str("Chunk: ", op_name(op), " at chunk byte ", chunk_pos_, " claims ", len,
                                     " bytes, only ", left - 9, " left in the chunk"));
        const std::uint8_t* b = &chunk_[chunk_pos_ + 9];
        const std::size_t n = static_cast<std::size_t>(len);
        const std::uint64_t rec = chunk_pos_;
        chunk_pos_ += 9 + n;
        switch (static_cast<Op>(op)) {
          case Op::kSchema:
            TN_RETURN_IF_ERROR(take_schema(b, n, chunk_at_));
            break;
          case Op::kChannel:
            TN_RETURN_IF_ERROR(take_channel(b, n, chunk_at_));
            break;
          case Op::kMessage: {
            if (n < 22)
              return fail(chunk_at_, str("Chunk: Message at chunk byte ", rec, " is shorter than its fields"));
            out.channel_id = get_u16(b);
            out.sequence = get_u32(b + 2);
            out.log_time = get_u64(b + 6);
            out.publish_time = get_u64(b + 14);
            out.data = b + 22;
            out.size = n - 22;
            if (!channels_.count(out.channel_id))
              return fail(chunk_at_, str("Chunk: Message at chunk byte ", rec, " is on channel ", out.channel_id,
                                         ", not defined before it"));
            return true;
          }
          default:
            return fail(chunk_at_, str("Chunk: ", op_name(op),
                                       " record inside a chunk (only Schema, Channel and "
                                       "Message may be there)"));
        }
      }
      in_chunk_ = false;
    }
    if (done_) return false;
    const std::uint32_t crc_before = data_crc_;
    std::uint8_t op = 0;
    std::uint64_t at = 0;
    auto got = read_record(op, record_, at);
    if (!got) return got.status();
    if (!*got) {
      done_ = true;  // no DataEnd: an unindexed file that simply ends (or one cut at a record boundary)
      return false;
    }
    switch (static_cast<Op>(op)) {
      case Op::kSchema:
        TN_RETURN_IF_ERROR(take_schema(record_.data(), record_.size(), at));
        break;
      case Op::kChannel:
        TN_RETURN_IF_ERROR(take_channel(record_.data(), record_.size(), at));
        break;
      case Op::kMessage: {
        if (record_.size() < 22) return fail(at, "Message is shorter than its fields");
        const std::uint8_t* b = record_.data();
        out.channel_id = get_u16(b);
        out.sequence = get_u32(b + 2);
        out.log_time = get_u64(b + 6);
        out.publish_time = get_u64(b + 14);
        out.data = b + 22;
        out.size = record_.size() - 22;
        if (!channels_.count(out.channel_id))
          return fail(at, str("Message on channel ", out.channel_id, ", not defined before it"));
        return true;
      }
      case Op::kChunk:
        TN_RETURN_IF_ERROR(load_chunk(record_, at));
        break;
      case Op::kMetadata: {
        Parser p(record_.data(), record_.size());
        Metadata m;
        m.name = p.string("name");
        m.values = p.string_map("metadata");
        if (!p.ok()) return fail(at, "Metadata: " + p.error());
        metadata_.push_back(std::move(m));
        break;
      }
      case Op::kDataEnd: {
        Parser p(record_.data(), record_.size());
        const std::uint32_t stored = p.u32("data_section_crc");
        if (!p.ok()) return fail(at, "DataEnd: " + p.error());
        if (stored != 0 && stored != crc_before)
          return fail(at, "DataEnd: data section CRC " + hex32(stored) + ", computed " + hex32(crc_before) +
                              " (the data section is corrupt)");
        data_end_seen_ = true;
        done_ = true;
        return false;
      }
      case Op::kHeader:
        return fail(at, "a second Header record");
      case Op::kFooter:
        return fail(at, "Footer before DataEnd");
      case Op::kMessageIndex:
      case Op::kAttachment:
        break;  // not needed for streaming
      default:
        if (op < 0x80 && op != static_cast<std::uint8_t>(Op::kMessageIndex))
          return fail(at, op_name(op) + " record in the data section");
        break;  // 0x80..0xFF: application records, skipped
    }
  }
}

Expected<Summary> Reader::read_summary() {
  const std::uint64_t tail = 8 + 1 + 8 + 20;  // footer record + magic
  if (file_size_ < 8 + tail)
    return InvalidArgument(path_, ": no footer: the file is ", file_size_,
                           " bytes, too short to be a finished MCAP file (the recorder was stopped without finishing "
                           "it?)");
  std::uint8_t f[tail];
  const std::uint64_t fat = file_size_ - tail;
  const std::uint64_t keep = file_pos_;
  TN_RETURN_IF_ERROR(read_exact(fat, f, tail, "footer"));
  if (std::memcmp(f + 29, kMagic.data(), 8) != 0)
    return InvalidArgument(path_,
                           ": no trailing magic: the file is not finished (truncated, or the recorder was "
                           "killed before it wrote the summary)");
  if (f[0] != static_cast<std::uint8_t>(Op::kFooter) || get_u64(f + 1) != 20)
    return fail(fat, "the record before the trailing magic is not a Footer");
  const std::uint64_t summary_start = get_u64(f + 9);
  const std::uint64_t offset_start = get_u64(f + 17);
  const std::uint32_t summary_crc = get_u32(f + 25);
  Summary s;
  if (summary_start == 0) return s;
  if (summary_start < 8 || summary_start > fat)
    return fail(fat, str("Footer: summary_start ", summary_start, " is outside the file"));
  if (offset_start != 0 && (offset_start < summary_start || offset_start > fat))
    return fail(fat, str("Footer: summary_offset_start ", offset_start, " is outside the summary"));
  std::vector<std::uint8_t> b(static_cast<std::size_t>(fat - summary_start + 1 + 8 + 16));
  TN_RETURN_IF_ERROR(read_exact(summary_start, b.data(), b.size(), "summary"));
  if (summary_crc != 0) {
    const std::uint32_t c = crc32(b.data(), b.size());
    if (c != summary_crc)
      return fail(summary_start, "summary CRC " + hex32(summary_crc) + ", computed " + hex32(c) + " (corrupt summary)");
  }
  const std::size_t end = static_cast<std::size_t>((offset_start ? offset_start : fat) - summary_start);
  std::size_t pos = 0;
  while (pos < end) {
    const std::uint64_t at = summary_start + pos;
    if (end - pos < 9) return fail(at, "summary: a record header is cut off");
    const std::uint8_t op = b[pos];
    const std::uint64_t len = get_u64(&b[pos + 1]);
    if (len > end - pos - 9) return fail(at, str("summary: ", op_name(op), " record runs past the summary section"));
    const std::uint8_t* r = &b[pos + 9];
    const std::size_t n = static_cast<std::size_t>(len);
    pos += 9 + n;
    Parser p(r, n);
    switch (static_cast<Op>(op)) {
      case Op::kSchema: {
        Schema sc = parse_schema(p);
        if (p.ok() && sc.id != 0) s.schemas[sc.id] = std::move(sc);
        break;
      }
      case Op::kChannel: {
        Channel c = parse_channel(p);
        if (p.ok()) s.channels[c.id] = std::move(c);
        break;
      }
      case Op::kStatistics: {
        Statistics st;
        st.message_count = p.u64("message_count");
        st.schema_count = p.u16("schema_count");
        st.channel_count = p.u32("channel_count");
        st.attachment_count = p.u32("attachment_count");
        st.metadata_count = p.u32("metadata_count");
        st.chunk_count = p.u32("chunk_count");
        st.message_start_time = p.u64("message_start_time");
        st.message_end_time = p.u64("message_end_time");
        if (!p.u16_u64_map("channel_message_counts", st.channel_message_counts))
          return fail(at, "Statistics: channel_message_counts is not a list of (u16, u64)");
        s.statistics = std::move(st);
        break;
      }
      case Op::kChunkIndex: {
        ChunkIndex ci;
        ci.message_start_time = p.u64("message_start_time");
        ci.message_end_time = p.u64("message_end_time");
        ci.chunk_start_offset = p.u64("chunk_start_offset");
        ci.chunk_length = p.u64("chunk_length");
        if (!p.u16_u64_map("message_index_offsets", ci.message_index_offsets))
          return fail(at, "ChunkIndex: message_index_offsets is not a list of (u16, u64)");
        ci.message_index_length = p.u64("message_index_length");
        ci.compression = p.string("compression");
        ci.compressed_size = p.u64("compressed_size");
        ci.uncompressed_size = p.u64("uncompressed_size");
        if (p.ok() && (ci.chunk_start_offset < 8 || ci.chunk_start_offset + ci.chunk_length > summary_start))
          return fail(at, str("ChunkIndex: chunk at ", ci.chunk_start_offset, " + ", ci.chunk_length,
                              " bytes is outside the data section"));
        if (p.ok()) s.chunk_indexes.push_back(std::move(ci));
        break;
      }
      case Op::kMetadataIndex: {
        MetadataIndex mi;
        mi.offset = p.u64("offset");
        mi.length = p.u64("length");
        mi.name = p.string("name");
        if (p.ok()) s.metadata_indexes.push_back(std::move(mi));
        break;
      }
      case Op::kAttachmentIndex:
        ++s.attachment_indexes;
        break;
      default:
        break;  // unknown summary records are skipped
    }
    if (!p.ok()) return fail(at, op_name(op) + ": " + p.error());
  }
  for (const auto& [id, c] : s.channels)
    if (c.schema_id != 0 && !s.schemas.count(c.schema_id))
      return fail(summary_start, str("summary: channel ", id, " ('", c.topic, "') refers to schema ", c.schema_id,
                                     ", which the summary does not hold"));
  // Put the stream back where it was.
  if (keep != file_pos_) {
    if (std::fseek(f_, static_cast<long>(keep), SEEK_SET) == 0) file_pos_ = keep;
  }
  return s;
}

Expected<std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>>> Reader::read_message_indexes(
    const ChunkIndex& chunk) {
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> out;
  if (chunk.message_index_length == 0) return out;
  const std::uint64_t start = chunk.chunk_start_offset + chunk.chunk_length;
  if (start + chunk.message_index_length > file_size_)
    return fail(start, "MessageIndex records run past the end of the file");
  std::vector<std::uint8_t> b(static_cast<std::size_t>(chunk.message_index_length));
  const std::uint64_t keep = file_pos_;
  TN_RETURN_IF_ERROR(read_exact(start, b.data(), b.size(), "message index"));
  std::size_t pos = 0;
  while (pos + 9 <= b.size()) {
    const std::uint64_t at = start + pos;
    const std::uint8_t op = b[pos];
    const std::uint64_t len = get_u64(&b[pos + 1]);
    if (len > b.size() - pos - 9) return fail(at, "MessageIndex runs past the chunk's index block");
    if (op == static_cast<std::uint8_t>(Op::kMessageIndex)) {
      Parser p(&b[pos + 9], static_cast<std::size_t>(len));
      const std::uint16_t ch = p.u16("channel_id");
      std::size_t rl = 0;
      const std::uint8_t* r = p.block32("records", rl);
      if (!p.ok() || rl % 16 != 0) return fail(at, "MessageIndex: records is not a list of (u64, u64)");
      auto& v = out[ch];
      for (std::size_t i = 0; i < rl; i += 16) v.emplace_back(get_u64(r + i), get_u64(r + i + 8));
    }
    pos += 9 + static_cast<std::size_t>(len);
  }
  if (keep != file_pos_) {
    if (std::fseek(f_, static_cast<long>(keep), SEEK_SET) == 0) file_pos_ = keep;
  }
  return out;
}

Expected<Metadata> Reader::read_metadata(const MetadataIndex& index) {
  if (index.length < 9 || index.offset + index.length > file_size_)
    return fail(index.offset, "MetadataIndex points outside the file");
  std::vector<std::uint8_t> b(static_cast<std::size_t>(index.length));
  const std::uint64_t keep = file_pos_;
  TN_RETURN_IF_ERROR(read_exact(index.offset, b.data(), b.size(), "metadata"));
  if (keep != file_pos_) {
    if (std::fseek(f_, static_cast<long>(keep), SEEK_SET) == 0) file_pos_ = keep;
  }
  if (b[0] != static_cast<std::uint8_t>(Op::kMetadata) || get_u64(&b[1]) != index.length - 9)
    return fail(index.offset, "MetadataIndex does not point at a Metadata record");
  Parser p(&b[9], b.size() - 9);
  Metadata m;
  m.name = p.string("name");
  m.values = p.string_map("metadata");
  if (!p.ok()) return fail(index.offset, "Metadata: " + p.error());
  return m;
}

const Schema* Reader::schema(std::uint16_t id) const {
  auto it = schemas_.find(id);
  return it == schemas_.end() ? nullptr : &it->second;
}
const Channel* Reader::channel(std::uint16_t id) const {
  auto it = channels_.find(id);
  return it == channels_.end() ? nullptr : &it->second;
}

}  // namespace tn::record
