#include "apps/service/serve_store.hpp"

#include <fmt/format.h>
#include <sqlite3.h>

#include <cstring>
#include <stdexcept>

namespace pendulum::serve {

bool is_status(const std::string& s) {
    for (const char* k : kStatuses)
        if (s == k) return true;
    return false;
}

bool is_terminal(const std::string& s) {
    return s == "done" || s == "failed" || s == "cancelled" || s == "interrupted";
}

namespace {

// A prepared statement that finalises itself; bind by 1-based index.
class Stmt {
  public:
    Stmt(sqlite3* db, const char* sql) : db_(db) {
        if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
            throw std::runtime_error(fmt::format("job store: {}: {}", sql, sqlite3_errmsg(db)));
    }
    ~Stmt() { sqlite3_finalize(s_); }
    Stmt(const Stmt&) = delete;
    Stmt& operator=(const Stmt&) = delete;

    Stmt& bind(int i, std::int64_t v) { return check(sqlite3_bind_int64(s_, i, v)); }
    Stmt& bind(int i, double v) { return check(sqlite3_bind_double(s_, i, v)); }
    Stmt& bind(int i, const std::string& v) {
        return check(
            sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
    }
    Stmt& bind_null(int i) { return check(sqlite3_bind_null(s_, i)); }
    Stmt& bind(int i, const std::optional<double>& v) { return v ? bind(i, *v) : bind_null(i); }

    // true: a row is available.
    bool step() {
        const int rc = sqlite3_step(s_);
        if (rc == SQLITE_ROW) return true;
        if (rc == SQLITE_DONE) return false;
        throw std::runtime_error(fmt::format("job store: {}", sqlite3_errmsg(db_)));
    }
    void run() {
        while (step()) {
        }
    }

    bool is_null(int c) const { return sqlite3_column_type(s_, c) == SQLITE_NULL; }
    std::int64_t i64(int c) const { return sqlite3_column_int64(s_, c); }
    double real(int c) const { return sqlite3_column_double(s_, c); }
    std::optional<double> opt_real(int c) const {
        return is_null(c) ? std::nullopt : std::optional<double>(real(c));
    }
    std::string text(int c) const {
        const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_, c));
        return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(s_, c)))
                 : std::string();
    }

  private:
    Stmt& check(int rc) {
        if (rc != SQLITE_OK)
            throw std::runtime_error(fmt::format("job store: bind: {}", sqlite3_errmsg(db_)));
        return *this;
    }
    sqlite3* db_;
    sqlite3_stmt* s_ = nullptr;
};

// A transaction that rolls back unless committed.
class Transaction {
  public:
    explicit Transaction(sqlite3* db) : db_(db) { exec("BEGIN IMMEDIATE"); }
    ~Transaction() {
        if (!done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    }
    void commit() {
        exec("COMMIT");
        done_ = true;
    }

  private:
    void exec(const char* sql) {
        char* err = nullptr;
        if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
            std::string msg = err ? err : "unknown error";
            sqlite3_free(err);
            throw std::runtime_error(fmt::format("job store: {}: {}", sql, msg));
        }
    }
    sqlite3* db_;
    bool done_ = false;
};

std::string gains_text(const std::vector<double>& x) { return nlohmann::json(x).dump(); }

std::vector<double> parse_gains(const std::string& text) {
    if (text.empty()) return {};
    return nlohmann::json::parse(text).get<std::vector<double>>();
}

constexpr const char* kJobColumns =
    "id, status, request, algorithm, created_at, started_at, finished_at, iteration, evaluations, "
    "best_cost, "
    "best_gains, result, error, attempts";

JobRecord read_job(const Stmt& s) {
    JobRecord j;
    j.id = s.i64(0);
    j.status = s.text(1);
    j.request = nlohmann::ordered_json::parse(s.text(2));
    j.algorithm = s.text(3);
    j.created_at = s.real(4);
    j.started_at = s.opt_real(5);
    j.finished_at = s.opt_real(6);
    j.iteration = static_cast<std::uint64_t>(s.i64(7));
    j.evaluations = static_cast<std::uint64_t>(s.i64(8));
    j.best_cost = s.opt_real(9);
    j.best_gains = parse_gains(s.text(10));
    if (!s.is_null(11)) j.result = nlohmann::ordered_json::parse(s.text(11));
    j.error = s.text(12);
    j.attempts = static_cast<int>(s.i64(13));
    return j;
}

}  // namespace

JobStore::JobStore(const std::string& path) {
    if (sqlite3_open_v2(path.c_str(), &db_,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                        nullptr) != SQLITE_OK) {
        const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
        sqlite3_close(db_);
        db_ = nullptr;
        throw std::runtime_error(fmt::format("{}: cannot open the job store: {}", path, msg));
    }
    sqlite3_busy_timeout(db_, 5000);
    try {
        exec("PRAGMA journal_mode=WAL");
        // NORMAL in WAL mode: a committed transaction survives a crash of the process (kill -9);
        // only a power cut may lose the last few, never corrupt the file.
        exec("PRAGMA synchronous=NORMAL");
        exec("PRAGMA foreign_keys=ON");
        exec(
            "CREATE TABLE IF NOT EXISTS jobs ("
            " id INTEGER PRIMARY KEY AUTOINCREMENT,"
            " status TEXT NOT NULL,"
            " request TEXT NOT NULL,"
            " algorithm TEXT NOT NULL,"
            " created_at REAL NOT NULL, started_at REAL, finished_at REAL,"
            " iteration INTEGER NOT NULL DEFAULT 0, evaluations INTEGER NOT NULL DEFAULT 0,"
            " best_cost REAL, best_gains TEXT NOT NULL DEFAULT '',"
            " result TEXT, error TEXT NOT NULL DEFAULT '', attempts INTEGER NOT NULL DEFAULT 0)");
        exec("CREATE INDEX IF NOT EXISTS jobs_status ON jobs(status, id)");
        exec(
            "CREATE TABLE IF NOT EXISTS history ("
            " job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,"
            " seq INTEGER NOT NULL,"
            " iteration INTEGER NOT NULL, evaluations INTEGER NOT NULL, wall_time_s REAL NOT NULL,"
            " best_cost REAL NOT NULL, best_x TEXT NOT NULL,"
            " PRIMARY KEY (job_id, seq)) WITHOUT ROWID");
    } catch (...) {
        sqlite3_close(db_);
        db_ = nullptr;
        throw;
    }
}

JobStore::~JobStore() {
    if (db_) sqlite3_close(db_);
}

void JobStore::exec(const char* sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
        std::string msg = err ? err : "unknown error";
        sqlite3_free(err);
        throw std::runtime_error(fmt::format("job store: {}", msg));
    }
}

std::int64_t JobStore::insert(const nlohmann::ordered_json& request, const std::string& algorithm,
                              double now) {
    std::lock_guard lock(mutex_);
    Stmt s(db_,
           "INSERT INTO jobs (status, request, algorithm, created_at) VALUES ('queued', ?, ?, ?)");
    s.bind(1, request.dump()).bind(2, algorithm).bind(3, now).run();
    return sqlite3_last_insert_rowid(db_);
}

std::optional<JobRecord> JobStore::get(std::int64_t id) {
    std::lock_guard lock(mutex_);
    Stmt s(db_, fmt::format("SELECT {} FROM jobs WHERE id = ?", kJobColumns).c_str());
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return read_job(s);
}

std::vector<JobRecord> JobStore::list(const std::string& status, std::size_t limit) {
    std::lock_guard lock(mutex_);
    const std::string sql = fmt::format("SELECT {} FROM jobs {} ORDER BY id DESC LIMIT ?",
                                        kJobColumns, status.empty() ? "" : "WHERE status = ?");
    Stmt s(db_, sql.c_str());
    int i = 1;
    if (!status.empty()) s.bind(i++, status);
    s.bind(i, static_cast<std::int64_t>(limit));
    std::vector<JobRecord> out;
    while (s.step()) out.push_back(read_job(s));
    return out;
}

std::vector<JobSummary> JobStore::summaries(const std::string& status, std::size_t limit,
                                            std::int64_t before) {
    std::lock_guard lock(mutex_);
    const std::string sql = fmt::format(
        "SELECT id, status, json_remove(request, '$.scenario'), json_type(request, '$.scenario'),"
        " CASE json_type(request, '$.scenario') WHEN 'text' THEN json_extract(request, "
        "'$.scenario') WHEN 'object' THEN json_extract(request, '$.scenario.name') END,"
        " algorithm, created_at, started_at, finished_at, iteration, evaluations, best_cost,"
        " best_gains, error, attempts FROM jobs WHERE id < ? {} ORDER BY id DESC LIMIT ?",
        status.empty() ? "" : "AND status = ?");
    Stmt s(db_, sql.c_str());
    int i = 1;
    s.bind(i++, before);
    if (!status.empty()) s.bind(i++, status);
    s.bind(i, static_cast<std::int64_t>(limit));
    std::vector<JobSummary> out;
    while (s.step()) {
        JobSummary j;
        j.id = s.i64(0);
        j.status = s.text(1);
        j.request = nlohmann::ordered_json::parse(s.text(2));
        j.inline_scenario = s.text(3) == "object";
        if (!s.is_null(4)) j.scenario_name = s.text(4);
        j.algorithm = s.text(5);
        j.created_at = s.real(6);
        j.started_at = s.opt_real(7);
        j.finished_at = s.opt_real(8);
        j.iteration = static_cast<std::uint64_t>(s.i64(9));
        j.evaluations = static_cast<std::uint64_t>(s.i64(10));
        j.best_cost = s.opt_real(11);
        j.best_gains = parse_gains(s.text(12));
        j.error = s.text(13);
        j.attempts = static_cast<int>(s.i64(14));
        out.push_back(std::move(j));
    }
    return out;
}

std::size_t JobStore::count(const std::string& status) {
    std::lock_guard lock(mutex_);
    Stmt s(db_, status.empty() ? "SELECT COUNT(*) FROM jobs"
                               : "SELECT COUNT(*) FROM jobs WHERE status = ?");
    if (!status.empty()) s.bind(1, status);
    s.step();
    return static_cast<std::size_t>(s.i64(0));
}

void JobStore::mark_running(std::int64_t id, double now) {
    std::lock_guard lock(mutex_);
    Transaction t(db_);
    Stmt(db_, "DELETE FROM history WHERE job_id = ?").bind(1, id).run();
    Stmt(db_,
         "UPDATE jobs SET status = 'running', started_at = ?, finished_at = NULL, iteration = 0, "
         "evaluations = 0,"
         " best_cost = NULL, best_gains = '', result = NULL, error = '', attempts = attempts + 1 "
         "WHERE id = ?")
        .bind(1, now)
        .bind(2, id)
        .run();
    t.commit();
}

void JobStore::append_progress(std::int64_t id, const opt::HistoryRow& row) {
    std::lock_guard lock(mutex_);
    Transaction t(db_);
    const std::string x = gains_text(row.best_x);
    Stmt(db_,
         "INSERT INTO history (job_id, seq, iteration, evaluations, wall_time_s, best_cost, best_x)"
         " VALUES (?, COALESCE((SELECT MAX(seq) FROM history WHERE job_id = ?) + 1, 0), ?, ?, ?, "
         "?, ?)")
        .bind(1, id)
        .bind(2, id)
        .bind(3, static_cast<std::int64_t>(row.iteration))
        .bind(4, static_cast<std::int64_t>(row.evaluations))
        .bind(5, row.wall_time_s)
        .bind(6, row.best_cost)
        .bind(7, x)
        .run();
    Stmt(db_,
         "UPDATE jobs SET iteration = ?, evaluations = ?, best_cost = ?, best_gains = ? WHERE id = "
         "?")
        .bind(1, static_cast<std::int64_t>(row.iteration))
        .bind(2, static_cast<std::int64_t>(row.evaluations))
        .bind(3, row.best_cost)
        .bind(4, x)
        .bind(5, id)
        .run();
    t.commit();
}

void JobStore::finish(std::int64_t id, const std::string& status,
                      const std::optional<nlohmann::ordered_json>& result, const std::string& error,
                      double now) {
    std::lock_guard lock(mutex_);
    Stmt s(db_, "UPDATE jobs SET status = ?, result = ?, error = ?, finished_at = ? WHERE id = ?");
    s.bind(1, status);
    if (result)
        s.bind(2, result->dump());
    else
        s.bind_null(2);
    s.bind(3, error).bind(4, now).bind(5, id).run();
}

std::vector<opt::HistoryRow> JobStore::history(std::int64_t id) {
    std::lock_guard lock(mutex_);
    Stmt s(db_,
           "SELECT iteration, evaluations, wall_time_s, best_cost, best_x FROM history WHERE "
           "job_id = ? ORDER BY seq");
    s.bind(1, id);
    std::vector<opt::HistoryRow> rows;
    while (s.step()) {
        opt::HistoryRow r;
        r.iteration = static_cast<std::uint64_t>(s.i64(0));
        r.evaluations = static_cast<std::uint64_t>(s.i64(1));
        r.wall_time_s = s.real(2);
        r.best_cost = s.real(3);
        r.best_x = parse_gains(s.text(4));
        rows.push_back(std::move(r));
    }
    return rows;
}

std::vector<std::int64_t> JobStore::recover(bool resume) {
    std::lock_guard lock(mutex_);
    Transaction t(db_);
    Stmt(db_,
         "UPDATE jobs SET status = 'interrupted', error = 'the server stopped while the job ran'"
         " WHERE status = 'running'")
        .run();
    if (resume) Stmt(db_, "UPDATE jobs SET status = 'queued' WHERE status = 'interrupted'").run();
    std::vector<std::int64_t> ids;
    Stmt s(db_, "SELECT id FROM jobs WHERE status = 'queued' ORDER BY id");
    while (s.step()) ids.push_back(s.i64(0));
    t.commit();
    return ids;
}

std::string JobStore::integrity_check() {
    std::lock_guard lock(mutex_);
    Stmt s(db_, "PRAGMA integrity_check");
    std::string out;
    while (s.step()) out += (out.empty() ? "" : "; ") + s.text(0);
    return out;
}

}  // namespace pendulum::serve
