#include "core/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <random>

#include "core/errors.hpp"

namespace pendulum {

namespace fs = std::filesystem;

namespace {

std::string errno_text(int err) { return std::strerror(err); }

fs::path folder_of(const std::string& path) {
    fs::path parent = fs::path(path).parent_path();
    return parent.empty() ? fs::path(".") : parent;
}

// /dev/stdout, /dev/stderr, /dev/fd/N, /proc/self/fd/N: the program's own descriptor N. Opening
// these paths anew would start a second file description at offset 0 (overwriting what was
// printed to a redirected stdout) or, for a regular file behind them, replace it.
std::optional<int> own_descriptor(const std::string& path) {
    if (path == "/dev/stdout") return 1;
    if (path == "/dev/stderr") return 2;
    for (const char* prefix : {"/dev/fd/", "/proc/self/fd/"}) {
        const std::string p = prefix;
        if (path.rfind(p, 0) != 0 || path.size() == p.size() || path.size() > p.size() + 6)
            continue;
        int n = 0;
        for (std::size_t i = p.size(); i < path.size(); ++i) {
            if (path[i] < '0' || path[i] > '9') return std::nullopt;
            n = n * 10 + (path[i] - '0');
        }
        return n;
    }
    return std::nullopt;
}

enum class Kind { missing, regular, stream, descriptor };

// What is at `path`, following links. `target` is where a regular file really is (a link
// resolved), so that the temporary file goes into that file's folder.
struct Target {
    Kind kind = Kind::missing;
    std::string path;
    struct stat st {};
    int fd = -1;  // Kind::descriptor
};

// Throws InputError for a path that cannot be an output.
Target classify(const std::string& path) {
    if (path.empty()) throw InputError(path, "", "empty output path");
    Target t;
    t.path = path;
    if (const auto fd = own_descriptor(path)) {
        const int flags = ::fcntl(*fd, F_GETFL);
        if (flags < 0)
            throw InputError(path, "", "descriptor " + std::to_string(*fd) + " is not open");
        if ((flags & O_ACCMODE) == O_RDONLY)
            throw InputError(path, "", "descriptor " + std::to_string(*fd) + " is read-only");
        t.kind = Kind::descriptor;
        t.fd = *fd;
        return t;
    }
    struct stat lst {};
    if (::lstat(path.c_str(), &lst) != 0) {
        if (errno != ENOENT) throw InputError(path, "", errno_text(errno));
        const fs::path folder = folder_of(path);
        std::error_code ec;
        if (!fs::is_directory(folder, ec))
            throw InputError(path, "", "folder " + folder.string() + " does not exist");
        return t;  // a new file
    }
    struct stat st = lst;
    if (S_ISLNK(lst.st_mode)) {
        if (::stat(path.c_str(), &st) != 0) {
            std::error_code ec;
            const auto to = fs::read_symlink(path, ec);
            throw InputError(path, "",
                             "is a symbolic link to " + (ec ? std::string("?") : to.string()) +
                                 ", which does not exist (" + errno_text(errno) + ")");
        }
    }
    t.st = st;
    if (S_ISDIR(st.st_mode)) throw InputError(path, "", "is a directory, not a file");
    if (S_ISBLK(st.st_mode))
        throw InputError(path, "", "is a block device; refusing to write onto it");
    if (S_ISSOCK(st.st_mode)) throw InputError(path, "", "is a socket, not a file");
    if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
        t.kind = Kind::stream;
        return t;
    }
    if (!S_ISREG(st.st_mode)) throw InputError(path, "", "is not a regular file");
    t.kind = Kind::regular;
    if (S_ISLNK(lst.st_mode)) {
        char resolved[PATH_MAX];
        if (!::realpath(path.c_str(), resolved))
            throw InputError(path, "", "cannot resolve the link: " + errno_text(errno));
        t.path = resolved;
    }
    return t;
}

void write_all(int fd, const std::string& content, const std::string& path) {
    const char* p = content.data();
    std::size_t left = content.size();
    while (left > 0) {
        const ssize_t n = ::write(fd, p, left);
        if (n < 0) {
            if (errno == EINTR) continue;
            throw OutputError(path, "write failed: " + errno_text(errno));
        }
        p += n;
        left -= static_cast<std::size_t>(n);
    }
}

std::string random_suffix() {
    static thread_local std::mt19937_64 gen{[] {
        std::random_device rd;
        return (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^
               static_cast<std::uint64_t>(::getpid());
    }()};
    static const char* digits = "0123456789abcdefghijklmnopqrstuvwxyz";
    std::string s;
    for (int i = 0; i < 12; ++i) s += digits[gen() % 36];
    return s;
}

void replace_atomically(const Target& t, const std::string& content, const std::string& shown) {
    const fs::path folder = folder_of(t.path);
    const std::string base = fs::path(t.path).filename().string();
    const bool existing = t.kind == Kind::regular;
    std::string tmp;
    int fd = -1;
    for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
        tmp = (folder / ("." + base + "." + random_suffix() + ".tmp")).string();
        // A new file gets the mode a plain create would (0666 less the umask); a replaced one
        // starts private and is given the old file's mode below.
        fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC,
                    existing ? 0600 : 0666);
        if (fd < 0 && errno != EEXIST)
            throw OutputError(shown, "cannot create a temporary file in " + folder.string() + ": " +
                                         errno_text(errno));
    }
    if (fd < 0) throw OutputError(shown, "cannot find a free temporary name in " + folder.string());
    try {
        if (existing) {
            // Owner first (chown clears set-id bits), then the mode; an owner we may not give
            // (not root) stays ours.
            if (::fchown(fd, t.st.st_uid, t.st.st_gid) != 0) {
                [[maybe_unused]] const int ignored =
                    ::fchown(fd, static_cast<uid_t>(-1), t.st.st_gid);
            }
            if (::fchmod(fd, t.st.st_mode & 07777) != 0)
                throw OutputError(shown, "cannot keep the file's mode: " + errno_text(errno));
        }
        write_all(fd, content, shown);
        if (::fsync(fd) != 0) throw OutputError(shown, "write failed: " + errno_text(errno));
    } catch (...) {
        ::close(fd);
        ::unlink(tmp.c_str());
        throw;
    }
    if (::close(fd) != 0) {
        const int err = errno;
        ::unlink(tmp.c_str());
        throw OutputError(shown, "write failed: " + errno_text(err));
    }
    if (::rename(tmp.c_str(), t.path.c_str()) != 0) {
        const int err = errno;
        ::unlink(tmp.c_str());
        throw OutputError(shown, "cannot rename into place: " + errno_text(err));
    }
    // The rename itself is durable once the folder is synced. A folder that cannot be synced
    // (some file systems refuse) leaves the file written and in place.
    const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dir >= 0) {
        ::fsync(dir);
        ::close(dir);
    }
}

}  // namespace

void check_writable(const std::string& path) {
    const Target t = classify(path);
    if (t.kind == Kind::descriptor) return;
    if (t.kind == Kind::stream) {
        if (::access(path.c_str(), W_OK) != 0)
            throw InputError(path, "", "cannot be written: " + errno_text(errno));
        return;
    }
    const fs::path folder = folder_of(t.path);
    if (::access(folder.c_str(), W_OK) != 0)
        throw InputError(path, "",
                         "folder " + folder.string() +
                             " is not writable (files are replaced by a new one written beside "
                             "them)");
}

void write_file_atomically(const std::string& path, const std::string& content) {
    Target t;
    try {
        t = classify(path);
    } catch (const InputError& e) {
        throw OutputError(path, e.problem());
    }
    if (t.kind == Kind::descriptor) {
        if (t.fd == 1) std::fflush(stdout);
        if (t.fd == 2) std::fflush(stderr);
        write_all(t.fd, content, path);
        return;
    }
    if (t.kind == Kind::stream) {
        // A device or a FIFO: written straight through (a FIFO's open waits for a reader).
        const int fd = ::open(path.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
        if (fd < 0) throw OutputError(path, "cannot open: " + errno_text(errno));
        try {
            write_all(fd, content, path);
        } catch (...) {
            ::close(fd);
            throw;
        }
        if (::close(fd) != 0) throw OutputError(path, "write failed: " + errno_text(errno));
        return;
    }
    replace_atomically(t, content, path);
}

}  // namespace pendulum
