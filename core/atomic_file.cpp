#include "core/atomic_file.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "core/errors.hpp"

namespace pendulum {

namespace fs = std::filesystem;

namespace {
fs::path folder_of(const std::string& path) {
    fs::path parent = fs::path(path).parent_path();
    return parent.empty() ? fs::path(".") : parent;
}
}  // namespace

void check_writable(const std::string& path) {
    if (path.empty()) throw InputError(path, "", "empty output path");
    std::error_code ec;
    if (fs::is_directory(path, ec)) throw InputError(path, "", "is a directory, not a file");
    const fs::path folder = folder_of(path);
    if (!fs::is_directory(folder, ec))
        throw InputError(path, "", "folder " + folder.string() + " does not exist");
    if (::access(folder.c_str(), W_OK) != 0)
        throw InputError(path, "", "folder " + folder.string() + " is not writable");
}

void write_file_atomically(const std::string& path, const std::string& content) {
    check_writable(path);
    const std::string tmp = path + ".tmp." + std::to_string(::getpid());
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw InputError(path, "", std::string("cannot write: ") + std::strerror(errno));
    const bool ok =
        std::fwrite(content.data(), 1, content.size(), f) == content.size() && std::fflush(f) == 0;
    const bool closed = std::fclose(f) == 0;
    if (!ok || !closed) {
        std::remove(tmp.c_str());
        throw InputError(path, "", "write failed (disk full?)");
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        const std::string why = std::strerror(errno);
        std::remove(tmp.c_str());
        throw InputError(path, "", "cannot rename into place: " + why);
    }
}

}  // namespace pendulum
