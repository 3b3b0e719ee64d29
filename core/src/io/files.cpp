#include <somato/core/io/files.h>
#include <somato/core/model/diagnostics.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <stdexcept>
#include <sys/stat.h>
#include <unistd.h>

namespace somato {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& message) {
  throw InputError({Diagnostic{path, 0, "file", "", message}});
}

std::string humanBytes(std::uint64_t bytes) {
  char buf[64];
  const double b = static_cast<double>(bytes);
  if (b >= 1e9)
    std::snprintf(buf, sizeof buf, "%.1f GB", b / 1e9);
  else if (b >= 1e6)
    std::snprintf(buf, sizeof buf, "%.1f MB", b / 1e6);
  else
    std::snprintf(buf, sizeof buf, "%llu bytes", static_cast<unsigned long long>(bytes));
  return buf;
}

}  // namespace

std::uint64_t defaultMaxInputBytes() {
  const long pages = sysconf(_SC_PHYS_PAGES);
  const long page_size = sysconf(_SC_PAGESIZE);
  const std::uint64_t floor = std::uint64_t(64) << 20;
  if (pages <= 0 || page_size <= 0) return std::uint64_t(1) << 31;
  const std::uint64_t half = static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page_size) / 2;
  return half < floor ? floor : half;
}

std::uint64_t checkInputFile(const std::string& path, const std::string& what,
                             std::uint64_t max_bytes) {
  if (path.empty()) fail(path, "no " + what + " given (empty file name)");
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int err = errno;
    if (err == ENOENT) fail(path, "cannot read the " + what + ": the file does not exist");
    fail(path, "cannot read the " + what + ": " + std::strerror(err));
  }
  if (S_ISDIR(st.st_mode)) fail(path, "is a directory, not a " + what);
  if (!S_ISREG(st.st_mode)) fail(path, "is not a regular file (a " + what + " was expected)");
  if (::access(path.c_str(), R_OK) != 0)
    fail(path, "cannot read the " + what + ": " + std::strerror(errno));
  const std::uint64_t size = static_cast<std::uint64_t>(st.st_size);
  if (size > max_bytes)
    fail(path, "the " + what + " is " + humanBytes(size) + ", larger than the " +
                   humanBytes(max_bytes) +
                   " this machine can read (half its memory); split the file or use a machine "
                   "with more memory");
  return size;
}

std::string readInputFile(const std::string& path, const std::string& what,
                          std::uint64_t max_bytes) {
  const std::uint64_t size = checkInputFile(path, what, max_bytes);
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) fail(path, "cannot read the " + what + ": " + std::strerror(errno));
  std::string bytes;
  bytes.resize(static_cast<size_t>(size));
  const size_t got = size ? std::fread(bytes.data(), 1, bytes.size(), f) : 0;
  const bool error = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (error) fail(path, "error while reading the " + what + ": " + std::strerror(err));
  bytes.resize(got);  // the file may have shrunk since stat()
  return bytes;
}

void writeFileAtomically(const std::string& path, const std::string& bytes) {
  const std::string temp = path + ".partial-" + std::to_string(::getpid());
  auto failWrite = [&](const std::string& why) {
    std::remove(temp.c_str());
    throw std::runtime_error("cannot write '" + path + "': " + why);
  };
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int err = errno;
    throw std::runtime_error("cannot write '" + path + "': " + std::strerror(err));
  }
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      failWrite(std::strerror(err));
    }
    done += static_cast<size_t>(n);
  }
  if (::close(fd) != 0) failWrite(std::strerror(errno));
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) failWrite("it is a directory");
  if (std::rename(temp.c_str(), path.c_str()) != 0) failWrite(std::strerror(errno));
}

}  // namespace somato
