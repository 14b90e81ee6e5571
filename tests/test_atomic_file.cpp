// Output writes (core/atomic_file.cpp): what is at the path decides what a write does. Each case
// checks the file system afterwards with stat(2), independently of the code under test.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "core/atomic_file.hpp"
#include "core/errors.hpp"

using namespace pendulum;
namespace fs = std::filesystem;

namespace {

std::string make_temp_dir() {
    std::string tmpl = (fs::temp_directory_path() / "atomic-file-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    return tmpl;
}

struct TempDir {
    std::string path = make_temp_dir();
    ~TempDir() {
        std::error_code ec;
        fs::permissions(path, fs::perms::owner_all, fs::perm_options::add, ec);
        fs::remove_all(path, ec);
    }
    std::string operator/(const std::string& name) const { return path + "/" + name; }
};

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

void spit(const std::string& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

struct stat lstat_of(const std::string& path) {
    struct stat st {};
    EXPECT_EQ(::lstat(path.c_str(), &st), 0) << path;
    return st;
}

// Names in the folder (a leftover temporary file would show here).
std::vector<std::string> entries(const std::string& dir) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename());
    std::sort(names.begin(), names.end());
    return names;
}

mode_t current_umask() {
    const mode_t m = ::umask(022);
    ::umask(m);
    return m;
}

}  // namespace

TEST(AtomicFile, NewFileGetsThePlainCreateModeAndNoTemporaryIsLeft) {
    TempDir d;
    write_file_atomically(d / "out.csv", "a,b\n1,2\n");
    EXPECT_EQ(slurp(d / "out.csv"), "a,b\n1,2\n");
    const auto st = lstat_of(d / "out.csv");
    EXPECT_TRUE(S_ISREG(st.st_mode));
    EXPECT_EQ(st.st_mode & 0777, 0666 & ~current_umask());
    EXPECT_EQ(entries(d.path), std::vector<std::string>{"out.csv"});
}

TEST(AtomicFile, ReplacingAFileKeepsItsMode) {
    TempDir d;
    spit(d / "secret.csv", "old\n");
    ASSERT_EQ(::chmod((d / "secret.csv").c_str(), 0600), 0);
    write_file_atomically(d / "secret.csv", "new\n");
    EXPECT_EQ(slurp(d / "secret.csv"), "new\n");
    EXPECT_EQ(lstat_of(d / "secret.csv").st_mode & 07777, 0600u);
    ASSERT_EQ(::chmod((d / "secret.csv").c_str(), 0640), 0);
    write_file_atomically(d / "secret.csv", "newer\n");
    EXPECT_EQ(lstat_of(d / "secret.csv").st_mode & 07777, 0640u);
    EXPECT_EQ(entries(d.path), std::vector<std::string>{"secret.csv"});
}

TEST(AtomicFile, ACharacterDeviceIsWrittenThroughNotReplaced) {
    TempDir d;
    // A private null device (root can make one); elsewhere the real /dev/null, which a
    // non-root process could not replace anyway.
    std::string dev = d / "null";
    if (::mknod(dev.c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0) dev = "/dev/null";
    write_file_atomically(dev, "discarded\n");
    const auto st = lstat_of(dev);
    EXPECT_TRUE(S_ISCHR(st.st_mode)) << dev << " is no longer a character device";
    EXPECT_EQ(st.st_rdev, makedev(1, 3));
    check_writable(dev);  // a device is a fine output
}

TEST(AtomicFile, AFullDeviceReportsTheWriteFailureNamingThePath) {
    try {
        write_file_atomically("/dev/full", std::string(100000, 'x'));
        FAIL() << "no error";
    } catch (const OutputError& e) {
        EXPECT_NE(std::string(e.what()).find("/dev/full"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("No space left"), std::string::npos) << e.what();
    }
}

TEST(AtomicFile, AFifoIsWrittenThroughToItsReader) {
    TempDir d;
    const std::string fifo = d / "pipe";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    std::string got;
    std::thread reader([&] { got = slurp(fifo); });
    write_file_atomically(fifo, "through the pipe\n");
    reader.join();
    EXPECT_EQ(got, "through the pipe\n");
    EXPECT_TRUE(S_ISFIFO(lstat_of(fifo).st_mode));
}

TEST(AtomicFile, AnOwnDescriptorPathWritesToThatDescriptor) {
    int p[2];
    ASSERT_EQ(::pipe(p), 0);
    write_file_atomically("/dev/fd/" + std::to_string(p[1]), "to fd\n");
    ::close(p[1]);
    char buf[64] = {};
    const ssize_t n = ::read(p[0], buf, sizeof buf);
    ::close(p[0]);
    EXPECT_EQ(std::string(buf, static_cast<std::size_t>(std::max<ssize_t>(n, 0))), "to fd\n");
    EXPECT_THROW(check_writable("/dev/fd/987"), InputError);  // not open
}

TEST(AtomicFile, ASymlinkToAFileIsFollowedAndStaysALink) {
    TempDir d;
    fs::create_directory(d / "real");
    spit(d / "real/data.csv", "old\n");
    ASSERT_EQ(::chmod((d / "real/data.csv").c_str(), 0604), 0);
    fs::create_symlink("real/data.csv", d / "link.csv");
    write_file_atomically(d / "link.csv", "new\n");
    EXPECT_TRUE(S_ISLNK(lstat_of(d / "link.csv").st_mode));
    EXPECT_EQ(slurp(d / "real/data.csv"), "new\n");
    EXPECT_EQ(lstat_of(d / "real/data.csv").st_mode & 07777, 0604u);
    EXPECT_EQ(entries(d / "real"), std::vector<std::string>{"data.csv"});
}

TEST(AtomicFile, ADanglingSymlinkIsRefusedAndNothingIsCreated) {
    TempDir d;
    fs::create_symlink("nowhere/x.csv", d / "dangling.csv");
    EXPECT_THROW(check_writable(d / "dangling.csv"), InputError);
    EXPECT_THROW(write_file_atomically(d / "dangling.csv", "x"), OutputError);
    EXPECT_EQ(entries(d.path), std::vector<std::string>{"dangling.csv"});
}

TEST(AtomicFile, APlantedLinkAtTheOldTemporaryNameIsNotFollowed) {
    TempDir d;
    spit(d / "victim", "precious\n");
    // The name the old code used (PATH.tmp.PID), and a few guesses in the new style's place.
    fs::create_symlink(d / "victim", d / ("out.csv.tmp." + std::to_string(::getpid())));
    fs::create_symlink(d / "victim", d / ".out.csv.tmp");
    write_file_atomically(d / "out.csv", "result\n");
    EXPECT_EQ(slurp(d / "victim"), "precious\n");
    EXPECT_EQ(slurp(d / "out.csv"), "result\n");
    EXPECT_TRUE(S_ISREG(lstat_of(d / "out.csv").st_mode));
    EXPECT_EQ(entries(d.path).size(), 4u);  // victim, out.csv and the two planted links
}

TEST(AtomicFile, ADirectoryABlockDeviceAndAMissingFolderAreRefused) {
    TempDir d;
    EXPECT_THROW(check_writable(d.path), InputError);
    EXPECT_THROW(check_writable(d / "missing/x.csv"), InputError);
    EXPECT_THROW(write_file_atomically(d / "missing/x.csv", "x"), OutputError);
    const std::string blk = d / "disk";
    if (::mknod(blk.c_str(), S_IFBLK | 0600, makedev(7, 200)) == 0) {
        EXPECT_THROW(check_writable(blk), InputError);
        EXPECT_THROW(write_file_atomically(blk, "x"), OutputError);
        EXPECT_TRUE(S_ISBLK(lstat_of(blk).st_mode));
    }
}

// A file in a folder the writer may not write: the file cannot be replaced atomically, so the
// write is refused up front (check_writable) and at the end (OutputError), and the file is left
// as it was. Root ignores permission bits, so as root the check runs in a child that drops to
// the unprivileged uid 65534.
TEST(AtomicFile, AReadOnlyFolderIsRefusedAndTheFileKept) {
    TempDir d;
    fs::create_directory(d / "ro");
    spit(d / "ro/out.csv", "old\n");
    ASSERT_EQ(::chmod((d / "ro/out.csv").c_str(), 0666), 0);
    ASSERT_EQ(::chmod((d / "ro").c_str(), 0555), 0);
    ASSERT_EQ(::chmod(d.path.c_str(), 0755), 0);
    const std::string target = d / "ro/out.csv";
    auto attempt = [&]() -> int {
        int bits = 0;
        try {
            check_writable(target);
        } catch (const InputError& e) {
            if (std::string(e.what()).find("not writable") != std::string::npos) bits |= 1;
        }
        try {
            write_file_atomically(target, "new\n");
        } catch (const OutputError&) {
            bits |= 2;
        }
        return bits;
    };
    int bits = 0;
    if (::geteuid() == 0) {
        const pid_t pid = ::fork();
        ASSERT_GE(pid, 0);
        if (pid == 0) {
            if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(100);
            ::_exit(attempt());
        }
        int status = 0;
        ASSERT_EQ(::waitpid(pid, &status, 0), pid);
        ASSERT_TRUE(WIFEXITED(status));
        bits = WEXITSTATUS(status);
        ASSERT_NE(bits, 100) << "could not drop privileges";
    } else {
        bits = attempt();
    }
    EXPECT_EQ(bits, 3) << "1: refused up front, 2: refused at the write";
    EXPECT_EQ(slurp(target), "old\n");
    EXPECT_EQ(entries(d / "ro"), std::vector<std::string>{"out.csv"});
}
