#include "file_util.hpp"

#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace tn::map::detail {

Expected<std::string> read_whole_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.empty()) return InvalidArgument("empty file name");
  if (!fs::exists(path, ec)) return Error(ErrorCode::kNotFound, path, ": no such file");
  if (fs::is_directory(path, ec)) return Error(ErrorCode::kIo, path, ": is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error(ErrorCode::kIo, path, ": cannot open for reading");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Error(ErrorCode::kIo, path, ": read error");
  return bytes;
}

Status write_whole_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Error(ErrorCode::kIo, path, ": cannot open for writing");
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return Error(ErrorCode::kIo, path, ": write error");
  return Status::Ok();
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace tn::map::detail
