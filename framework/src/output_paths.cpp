#include <receptune/output_paths.hpp>

#include <cctype>
#include <fstream>
#include <system_error>
#include <unistd.h>

#include <receptune/error.hpp>

namespace receptune {

namespace {

constexpr std::size_t kMaxNameBytes = 128;

bool safe_byte(unsigned char c) {
  return std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '+' || c == '=';
}

}  // namespace

bool is_path_safe_name(const std::string& name) {
  if (name.empty() || name.size() > kMaxNameBytes || name.front() == '.') return false;
  for (unsigned char c : name)
    if (!safe_byte(c)) return false;
  return true;
}

std::string path_safe_name(const std::string& name) {
  if (name.empty()) return "unnamed";
  std::string out = name.substr(0, kMaxNameBytes);
  for (char& c : out)
    if (!safe_byte(static_cast<unsigned char>(c))) c = '_';
  if (out.front() == '.') out.front() = '_';
  return out;
}

void require_writable_folder(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error("cannot create output folder '" + dir.string() + "': " + ec.message());
  if (!fs::is_directory(dir, ec)) throw Error("output folder '" + dir.string() + "' is not a folder");
  const fs::path probe = dir / (".receptune-write-probe-" + std::to_string(::getpid()));
  {
    std::ofstream f(probe);
    if (!f || !(f << "probe\n") || !f.flush())
      throw Error("output folder '" + dir.string() + "' is not writable");
  }
  fs::remove(probe, ec);
}

void write_text_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path);
  if (!f || !(f << text) || !f.flush()) throw Error("cannot write '" + path.string() + "'");
}

}  // namespace receptune
