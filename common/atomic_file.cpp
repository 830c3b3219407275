#include "common/atomic_file.hpp"

#include <cerrno>
#include <string>
#include <system_error>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace vvs {
namespace {

[[noreturn]] void throw_errno(const std::string& what, const std::filesystem::path& p) {
  throw std::system_error(errno, std::generic_category(), what + " " + p.string());
}

// Closes the descriptor and removes the temporary file unless released.
struct TempFile {
  int fd = -1;
  std::filesystem::path path;
  bool keep = false;
  ~TempFile() {
    if (fd >= 0) ::close(fd);
    if (!keep) ::unlink(path.c_str());
  }
};

}  // namespace

void write_file_atomically(const std::filesystem::path& target, std::string_view contents,
                           unsigned mode) {
  const auto folder = target.has_parent_path() ? target.parent_path() : ".";
  std::string pattern = (folder / ("." + target.filename().string() + ".XXXXXX")).string();
  TempFile tmp;
  tmp.fd = ::mkstemp(pattern.data());
  if (tmp.fd < 0) throw_errno("cannot create a temporary file next to", target);
  tmp.path = pattern;
  if (::fchmod(tmp.fd, static_cast<mode_t>(mode)) != 0) throw_errno("cannot chmod", tmp.path);

  const char* p = contents.data();
  std::size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(tmp.fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw_errno("cannot write", tmp.path);
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(tmp.fd) != 0) throw_errno("cannot fsync", tmp.path);
  if (::close(tmp.fd) != 0) {
    tmp.fd = -1;
    throw_errno("cannot close", tmp.path);
  }
  tmp.fd = -1;
  if (::rename(tmp.path.c_str(), target.c_str()) != 0) throw_errno("cannot rename onto", target);
  tmp.keep = true;

  // The rename is durable only once the folder entry is on disk.
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (dir < 0) throw_errno("cannot open folder", folder);
  const int rc = ::fsync(dir);
  ::close(dir);
  if (rc != 0) throw_errno("cannot fsync folder", folder);
}

}  // namespace vvs
