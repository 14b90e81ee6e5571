#include "apps/service/http_gate.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace pendulum::serve {

namespace {

double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

thread_local bool tl_close_after = false;

// A refused request's body was not read: closing at once would reset the connection (a close
// with unread bytes sends RST) and a client still sending would never read the answer. Half-
// close instead, then read and drop what it still sends: at most 1 s and 4 MiB.
void drain_before_close(int fd) {
    ::shutdown(fd, SHUT_WR);
    char buf[16384];
    std::size_t total = 0;
    const double end = now_s() + 1.0;
    while (total < (std::size_t{4} << 20)) {
        const double left = end - now_s();
        if (left <= 0) break;
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, static_cast<int>(left * 1000) + 1) <= 0) break;
        const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
        if (n <= 0) break;  // the client's end, or an error
        total += static_cast<std::size_t>(n);
    }
}

// accept() runs each new socket through the task queue: here, at once, in the accept thread
// (GatedServer::process_and_close_socket only hands the socket to the gate).
struct InlineQueue : httplib::TaskQueue {
    void enqueue(std::function<void()> fn) override { fn(); }
    void shutdown() override {}
};

std::string canned(int status, const char* reason, const std::string& message) {
    const std::string body = "{\"error\":\"" + message + "\",\"field\":null}";
    return "HTTP/1.1 " + std::to_string(status) + " " + reason +
           "\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: " +
           std::to_string(body.size()) + "\r\n\r\n" + body;
}

void address_of(int fd, bool peer, std::string& ip, int& port) {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    const int rc = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len)
                        : ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    ip.clear();
    port = 0;
    if (rc != 0) return;
    char buf[INET6_ADDRSTRLEN] = {};
    if (addr.ss_family == AF_INET) {
        const auto* a = reinterpret_cast<sockaddr_in*>(&addr);
        ::inet_ntop(AF_INET, &a->sin_addr, buf, sizeof buf);
        port = ntohs(a->sin_port);
    } else if (addr.ss_family == AF_INET6) {
        const auto* a = reinterpret_cast<sockaddr_in6*>(&addr);
        ::inet_ntop(AF_INET6, &a->sin6_addr, buf, sizeof buf);
        port = ntohs(a->sin6_port);
    }
    ip = buf;
}

// Waits until fd is ready for `events`, at most `seconds` (in slices, so that a stopping server
// ends the wait); false on timeout, error or stop.
bool wait_ready(int fd, short events, double seconds, const std::atomic<bool>& stopping) {
    const double end = now_s() + seconds;
    for (;;) {
        if (stopping.load()) return false;
        const double left = end - now_s();
        if (left <= 0) return false;
        pollfd p{fd, events, 0};
        const int ms = static_cast<int>(std::min(left, 0.1) * 1000) + 1;
        const int rc = ::poll(&p, 1, ms);
        if (rc > 0) return (p.revents & (events | POLLHUP | POLLERR)) != 0;
        if (rc < 0 && errno != EINTR) return false;
    }
}

// One request's stream: the head (known to be whole in the socket) is read at once; the body
// is read straight from the socket, never past what the request asks for (so a kept-alive
// connection keeps its next request), within the body deadline and size bound.
class ConnStream : public httplib::Stream {
  public:
    ConnStream(int fd, std::size_t head_len, const GateLimits& lim,
               const std::atomic<bool>& stopping)
        : fd_(fd),
          head_len_(head_len),
          lim_(lim),
          stopping_(stopping),
          body_deadline_(now_s() + lim.body_timeout_s) {}

    bool is_readable() const override {
        if (pos_ < head_.size()) return true;
        return wait_ready(fd_, POLLIN, body_deadline_ - now_s(), stopping_);
    }
    bool is_writable() const override {
        return wait_ready(fd_, POLLOUT, lim_.write_timeout_s, stopping_);
    }
    ssize_t read(char* ptr, size_t size) override {
        if (!head_loaded_) {
            head_loaded_ = true;
            head_.resize(head_len_);
            std::size_t got = 0;
            while (got < head_len_) {
                const ssize_t n = ::recv(fd_, head_.data() + got, head_len_ - got, MSG_DONTWAIT);
                if (n > 0) {
                    got += static_cast<std::size_t>(n);
                    continue;
                }
                if (n < 0 && (errno == EINTR)) continue;
                if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) &&
                    wait_ready(fd_, POLLIN, 1.0, stopping_))
                    continue;
                return -1;
            }
        }
        if (pos_ < head_.size()) {
            const std::size_t n = std::min(size, head_.size() - pos_);
            std::memcpy(ptr, head_.data() + pos_, n);
            pos_ += n;
            return static_cast<ssize_t>(n);
        }
        if (body_read_ >= lim_.max_body_bytes) return -1;
        for (;;) {
            if (!is_readable()) return -1;
            const std::size_t want = std::min(size, lim_.max_body_bytes - body_read_);
            const ssize_t n = ::recv(fd_, ptr, want, MSG_DONTWAIT);
            if (n > 0) {
                body_read_ += static_cast<std::size_t>(n);
                return n;
            }
            if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
            return -1;
        }
    }
    ssize_t write(const char* ptr, size_t size) override {
        for (;;) {
            if (!is_writable()) return -1;
            const ssize_t n = ::send(fd_, ptr, size, MSG_NOSIGNAL | MSG_DONTWAIT);
            if (n >= 0) return n;
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
            return -1;
        }
    }
    void get_remote_ip_and_port(std::string& ip, int& port) const override {
        address_of(fd_, true, ip, port);
    }
    void get_local_ip_and_port(std::string& ip, int& port) const override {
        address_of(fd_, false, ip, port);
    }
    socket_t socket() const override { return fd_; }

  private:
    int fd_;
    std::size_t head_len_;
    const GateLimits& lim_;
    const std::atomic<bool>& stopping_;
    double body_deadline_;
    bool head_loaded_ = false;
    std::string head_;
    std::size_t pos_ = 0;
    std::size_t body_read_ = 0;
};

}  // namespace

struct GatedServer::Impl {
    struct Conn {
        int fd = -1;
        std::string ip;
        double deadline = 0;
        bool idle = false;  // kept alive, waiting for the next request's first byte
        int served = 0;
    };

    GatedServer& server;
    GateLimits lim;
    int epfd = -1;
    int wake = -1;
    std::mutex m;
    std::unordered_map<int, Conn> waiting;  // in the gate
    std::unordered_map<std::string, int> per_client;
    int total = 0;
    std::deque<std::pair<Conn, std::size_t>> ready;  // whole heads, for the request threads
    std::condition_variable ready_cv;
    std::atomic<bool> stopping{false};
    std::thread gate;
    std::vector<std::thread> workers;
    bool shut = false;

    Impl(GatedServer& s, const GateLimits& l) : server(s), lim(l) {
        epfd = ::epoll_create1(EPOLL_CLOEXEC);
        wake = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
        epoll_event ev{};
        ev.events = EPOLLIN;
        ev.data.fd = wake;
        ::epoll_ctl(epfd, EPOLL_CTL_ADD, wake, &ev);
        gate = std::thread([this] { gate_loop(); });
        for (int i = 0; i < lim.threads; ++i) workers.emplace_back([this] { worker_loop(); });
    }

    // Forgets the connection (counts included) and closes it, after an optional canned answer.
    void release(const Conn& c, const std::string& answer = {}, bool drain = false) {
        if (!answer.empty())
            ::send(c.fd, answer.data(), answer.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
        if (drain) drain_before_close(c.fd);  // still counted: the per-client cap holds
        {
            std::lock_guard lk(m);
            --total;
            if (--per_client[c.ip] <= 0) per_client.erase(c.ip);
        }
        ::shutdown(c.fd, SHUT_RDWR);
        ::close(c.fd);
    }

    void watch(Conn c) {
        const int fd = c.fd;
        {
            std::lock_guard lk(m);
            waiting[fd] = std::move(c);
        }
        epoll_event ev{};
        ev.events = EPOLLIN | EPOLLRDHUP | EPOLLET;
        ev.data.fd = fd;
        ::epoll_ctl(epfd, EPOLL_CTL_ADD, fd, &ev);
    }

    void admit(int fd) {
        Conn c;
        c.fd = fd;
        int port = 0;
        address_of(fd, true, c.ip, port);
        bool refused = false, full = false;
        {
            std::lock_guard lk(m);
            if (stopping.load() || total >= lim.max_connections)
                refused = full = true;
            else if (per_client[c.ip] >= lim.max_per_client)
                refused = true;
            if (!refused) {
                ++total;
                ++per_client[c.ip];
            } else if (per_client[c.ip] == 0) {
                per_client.erase(c.ip);
            }
        }
        if (refused) {
            const std::string answer =
                canned(503, "Service Unavailable",
                       full ? "the server has too many connections; try again later"
                            : "too many connections from this address; close some and try again");
            ::send(fd, answer.data(), answer.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
            ::shutdown(fd, SHUT_RDWR);
            ::close(fd);
            return;
        }
        c.deadline = now_s() + lim.head_timeout_s;
        watch(std::move(c));
    }

    // Called when fd may have new bytes: a whole head goes to the request threads.
    void inspect(int fd, std::vector<char>& buf) {
        const ssize_t n = ::recv(fd, buf.data(), buf.size(), MSG_PEEK | MSG_DONTWAIT);
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return;
        Conn c;
        {
            std::lock_guard lk(m);
            const auto it = waiting.find(fd);
            if (it == waiting.end()) return;
            if (n > 0) {
                const std::string_view seen(buf.data(), static_cast<std::size_t>(n));
                const auto end = seen.find("\r\n\r\n");
                if (end == std::string_view::npos &&
                    static_cast<std::size_t>(n) <= lim.max_head_bytes) {
                    if (it->second.idle) {  // a new request begins: its head has a deadline
                        it->second.idle = false;
                        it->second.deadline = now_s() + lim.head_timeout_s;
                    }
                    return;
                }
                c = std::move(it->second);
                waiting.erase(it);
                ::epoll_ctl(epfd, EPOLL_CTL_DEL, fd, nullptr);
                if (end != std::string_view::npos) {
                    ready.emplace_back(std::move(c), end + 4);
                    ready_cv.notify_one();
                    return;
                }
            } else {
                c = std::move(it->second);
                waiting.erase(it);
                ::epoll_ctl(epfd, EPOLL_CTL_DEL, fd, nullptr);
            }
        }
        // end of stream, an error, or a head too large
        release(c, n > 0 ? canned(431, "Request Header Fields Too Large",
                                  "the request head is too large")
                         : std::string());
    }

    void sweep() {
        const double t = now_s();
        std::vector<Conn> expired;
        {
            std::lock_guard lk(m);
            for (auto it = waiting.begin(); it != waiting.end();) {
                if (it->second.deadline <= t) {
                    ::epoll_ctl(epfd, EPOLL_CTL_DEL, it->first, nullptr);
                    expired.push_back(std::move(it->second));
                    it = waiting.erase(it);
                } else {
                    ++it;
                }
            }
        }
        for (const auto& c : expired)
            release(c, c.idle ? std::string()
                              : canned(408, "Request Timeout",
                                       "the request head did not arrive in time"));
    }

    void gate_loop() {
        std::vector<char> buf(lim.max_head_bytes + 1);
        epoll_event events[64];
        double last_sweep = now_s();
        while (!stopping.load()) {
            const int n = ::epoll_wait(epfd, events, 64, 50);
            for (int i = 0; i < n; ++i) {
                if (events[i].data.fd == wake) {
                    std::uint64_t v = 0;
                    [[maybe_unused]] const ssize_t r = ::read(wake, &v, sizeof v);
                    continue;
                }
                inspect(events[i].data.fd, buf);
            }
            if (now_s() - last_sweep >= 0.05) {
                sweep();
                last_sweep = now_s();
            }
        }
        std::vector<Conn> left;
        {
            std::lock_guard lk(m);
            for (auto& [fd, c] : waiting) left.push_back(std::move(c));
            waiting.clear();
        }
        for (const auto& c : left) release(c);
    }

    void worker_loop() {
        for (;;) {
            std::pair<Conn, std::size_t> job;
            {
                std::unique_lock lk(m);
                ready_cv.wait(lk, [&] { return stopping.load() || !ready.empty(); });
                if (ready.empty()) return;  // stopping
                job = std::move(ready.front());
                ready.pop_front();
            }
            serve(std::move(job.first), job.second);
        }
    }

    void serve(Conn c, std::size_t head_len) {
        ConnStream strm(c.fd, head_len, lim, stopping);
        tl_close_after = false;
        ++c.served;
        const bool last = stopping.load() || c.served >= lim.keep_alive_max;
        bool closed = false;
        const bool ok = server.process_request(strm, last, closed, nullptr);
        if (!ok || closed || last || tl_close_after || stopping.load()) {
            release(c, {}, ok && tl_close_after && !stopping.load());
            return;
        }
        c.idle = true;
        c.deadline = now_s() + lim.idle_timeout_s;
        watch(std::move(c));
    }

    void shut_down() {
        if (shut) return;
        shut = true;
        stopping.store(true);
        const std::uint64_t one = 1;
        [[maybe_unused]] const ssize_t w = ::write(wake, &one, sizeof one);
        {
            std::lock_guard lk(m);
            ready_cv.notify_all();
        }
        if (gate.joinable()) gate.join();
        for (auto& t : workers) t.join();
        workers.clear();
        std::deque<std::pair<Conn, std::size_t>> left;
        {
            std::lock_guard lk(m);
            left.swap(ready);
        }
        for (const auto& [c, len] : left) release(c);
        ::close(epfd);
        ::close(wake);
    }
};

GatedServer::GatedServer(const GateLimits& limits) : impl_(std::make_unique<Impl>(*this, limits)) {
    new_task_queue = [] { return new InlineQueue; };
    set_keep_alive_timeout(static_cast<time_t>(limits.idle_timeout_s));
}

GatedServer::~GatedServer() { impl_->shut_down(); }

void GatedServer::close_connection_after_answer() { tl_close_after = true; }

void GatedServer::shut_down() { impl_->shut_down(); }

bool GatedServer::process_and_close_socket(socket_t sock) {
    impl_->admit(sock);
    return true;
}

}  // namespace pendulum::serve
