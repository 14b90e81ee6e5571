#pragma once
// Output files. What a write does depends on what is at the path (see the README's reliability
// section):
//   - nothing, or a regular file: written whole and atomically: a temporary file created with
//     O_CREAT|O_EXCL|O_NOFOLLOW under an unpredictable name in the target's folder, given the old
//     file's mode (and owner, when run as root), fsync'ed, renamed over the target, and the
//     folder fsync'ed. An interrupted run never leaves half a file, and a planted link at some
//     temporary name is never followed.
//   - a symbolic link: followed (as editors do); the rules apply to what it points to, so a link
//     to a regular file keeps being a link and the file it points to is replaced. A dangling link
//     is refused.
//   - /dev/stdout, /dev/stderr, /dev/fd/N, /proc/self/fd/N: written to the program's own
//     descriptor N.
//   - a character device or a FIFO (/dev/null, a named pipe): written straight through, never
//     replaced.
//   - a directory, a block device or a socket: refused.
#include <stdexcept>
#include <string>

namespace pendulum {

// A write that failed after its input had been accepted (disk full, the folder vanished, an I/O
// error). what() reads "PATH: PROBLEM"; the programs name the flag in front of it and exit 1.
class OutputError : public std::runtime_error {
  public:
    OutputError(std::string path, const std::string& problem)
        : std::runtime_error(path + ": " + problem), path_(std::move(path)) {}
    const std::string& path() const noexcept { return path_; }

  private:
    std::string path_;
};

// Writes `content` to `path` as described above. Throws InputError(path, "", reason) when the
// path cannot be an output at all (a directory, a missing folder, a dangling link), OutputError
// when the write itself fails.
void write_file_atomically(const std::string& path, const std::string& content);

// Checks up front that `path` could be written (its folder exists and is writable, or it is a
// device or FIFO that can be opened for writing), so a bad output path fails before a long run,
// not after it. Throws InputError(path, "", reason).
void check_writable(const std::string& path);

}  // namespace pendulum
