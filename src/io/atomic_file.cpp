// write_file_atomically (dcoupling/io/output_files.hpp): a regular file replaced at once, a
// device, FIFO or socket written through.
#include <fcntl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <system_error>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/io/detail/interrupt_cleanup.hpp"
#include "dcoupling/io/output_files.hpp"
#include "output_internals.hpp"

namespace dcoupling::io {
namespace fs = std::filesystem;

fs::path temporary_name(const fs::path& directory, const std::string& name) {
  return directory / ("." + name + ".partial-" + value_text(::getpid()));
}

std::string reason(int error) { return std::strerror(error); }

namespace {

void write_all(int fd, const std::string& content) {
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::system_error(errno, std::generic_category());
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
}

int connect_socket(const fs::path& path) {
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  const std::string text = path.string();
  if (text.size() >= sizeof address.sun_path) {
    errno = ENAMETOOLONG;
    return -1;
  }
  std::memcpy(address.sun_path, text.c_str(), text.size() + 1);
  for (const int type : {SOCK_STREAM, SOCK_SEQPACKET, SOCK_DGRAM}) {
    const int fd = ::socket(AF_UNIX, type | SOCK_CLOEXEC, 0);
    if (fd < 0) return -1;
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0) return fd;
    const int error = errno;
    ::close(fd);
    if (error != EPROTOTYPE) {
      errno = error;
      return -1;
    }
  }
  return -1;
}

// A device, FIFO or socket is written as it is, never replaced by a regular file.
void write_through(const fs::path& path, const struct stat& st, const std::string& content) {
  std::cout.flush();  // /dev/stdout after what the verb already printed
  int fd = -1;
  bool own = true;
  if (S_ISSOCK(st.st_mode)) {
    // /dev/stdout when standard output is a socket cannot be opened: write to the descriptor.
    for (const int candidate : {STDOUT_FILENO, STDERR_FILENO}) {
      struct stat s {};
      if (::fstat(candidate, &s) == 0 && s.st_dev == st.st_dev && s.st_ino == st.st_ino) {
        fd = candidate, own = false;
        break;
      }
    }
    if (fd < 0) fd = connect_socket(path);
  } else {
    fd = ::open(path.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
  }
  if (fd < 0) throw std::runtime_error(path.string() + ": cannot open for writing (" + reason(errno) + ")");
  try {
    write_all(fd, content);
  } catch (const std::system_error& e) {
    if (own) ::close(fd);
    throw std::runtime_error(path.string() + ": write failed (" + reason(e.code().value()) + ")");
  }
  if (own && ::close(fd) != 0)
    throw std::runtime_error(path.string() + ": write failed (" + reason(errno) + ")");
}

// The file a chain of symlinks leads to (it may not exist yet).
fs::path resolve_links(const fs::path& path) {
  fs::path p = path;
  for (int hop = 0; hop < 40; ++hop) {
    std::error_code ec;
    if (!fs::is_symlink(fs::symlink_status(p, ec))) return p;
    const fs::path link = fs::read_symlink(p, ec);
    if (ec) return p;
    p = link.is_absolute() ? link : p.parent_path() / link;
  }
  throw std::runtime_error(path.string() + ": too many levels of symbolic links");
}

// `file` replaced at once: written unnamed (O_TMPFILE) or under a registered temporary name,
// then linked and renamed over it. `shown` is the path the user gave.
void replace_regular(const fs::path& file, const std::string& content, const fs::path& shown) {
  const fs::path dir = file.has_parent_path() ? file.parent_path() : fs::path(".");
  const fs::path temp = temporary_name(dir, file.filename().string());
  auto fail_in_dir = [&](int error) {
    if (error == ENOENT)
      return std::runtime_error(shown.string() + ": cannot write: the folder " + dir.string() +
                                " does not exist");
    return std::runtime_error(shown.string() + ": cannot write in " + dir.string() + " (" + reason(error) +
                              ")");
  };
  int slot = -1;
  int fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
  bool named = fd < 0;
  if (fd < 0 && errno != EISDIR && errno != EOPNOTSUPP && errno != EINVAL) throw fail_in_dir(errno);
  auto open_named = [&] {
    slot = register_temporary(temp);
    fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) {
      const int error = errno;
      unregister_temporary(slot);
      throw fail_in_dir(error);
    }
  };
  if (named) open_named();
  auto abandon = [&](const std::string& what, int error) {
    ::close(fd);
    if (named) ::unlink(temp.c_str());
    unregister_temporary(slot);
    return std::runtime_error(shown.string() + ": " + what + " (" + reason(error) + ")");
  };
  try {
    write_all(fd, content);
  } catch (const std::system_error& e) {
    throw abandon("write failed", e.code().value());
  }
  if (!named) {
    // The unnamed file gets its temporary name only now, complete.
    slot = register_temporary(temp);
    const std::string self = "/proc/self/fd/" + value_text(fd);
    ::unlink(temp.c_str());  // one left by a killed process with our pid
    if (::linkat(AT_FDCWD, self.c_str(), AT_FDCWD, temp.c_str(), AT_SYMLINK_FOLLOW) != 0) {
      unregister_temporary(slot);
      ::close(fd);
      named = true;  // no /proc: write it again under a name
      open_named();
      try {
        write_all(fd, content);
      } catch (const std::system_error& e) {
        throw abandon("write failed", e.code().value());
      }
    }
    named = true;
  }
  if (::close(fd) != 0) {
    const int error = errno;
    ::unlink(temp.c_str());
    unregister_temporary(slot);
    throw std::runtime_error(shown.string() + ": write failed (" + reason(error) + ")");
  }
  if (::rename(temp.c_str(), file.c_str()) != 0) {
    const int error = errno;
    ::unlink(temp.c_str());
    unregister_temporary(slot);
    throw std::runtime_error(shown.string() + ": cannot replace (" + reason(error) + ")");
  }
  unregister_temporary(slot);
}

}  // namespace

void write_file_atomically(const fs::path& path, const std::string& content) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) throw InvalidInput(path.string(), "a file", "a directory");
    if (!S_ISREG(st.st_mode)) return write_through(path, st, content);
  }
  replace_regular(resolve_links(path), content, path);
}

}  // namespace dcoupling::io
