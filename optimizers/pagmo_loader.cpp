#include "optimizers/pagmo_loader.hpp"

#include <dlfcn.h>
#include <fmt/format.h>
#include <link.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <system_error>

#ifndef TUNER_PLUGIN_BUILD_ID
// TUNER_PLUGIN_BUILD_ID, _REL_DIR, _BUILD_DIR and _INSTALL_DIR: set by optimizers/CMakeLists.txt.
#error "TUNER_PLUGIN_BUILD_ID: set by optimizers/CMakeLists.txt"
#endif

namespace opt {

namespace {

namespace fs = std::filesystem;

constexpr const char* kFileName = "tuner_pagmo.so";

std::mutex mutex;
const pagmo_plugin::Api* loaded = nullptr;
std::string loaded_path;
std::string chosen_path;  // set_pagmo_plugin_path

// The folder of the binary this function was linked into: the executable (/proc/self/exe;
// dladdr would give argv[0] for it) or the shared object (the Python module).
std::string holder_dir() {
    Dl_info info{};
    link_map* map = nullptr;
    if (dladdr1(reinterpret_cast<void*>(&holder_dir), &info, reinterpret_cast<void**>(&map),
                RTLD_DL_LINKMAP) == 0)
        return "";
    std::error_code ec;
    fs::path file;
    if (map && map->l_name && map->l_name[0] != '\0')
        file = map->l_name;
    else
        file = fs::read_symlink("/proc/self/exe", ec);
    if (ec || file.empty()) return "";
    const fs::path canonical = fs::weakly_canonical(fs::absolute(file, ec), ec);
    return ec ? file.parent_path().string() : canonical.parent_path().string();
}

}  // namespace

std::vector<std::string> pagmo_plugin_candidates() {
    if (const char* env = std::getenv("TUNER_PAGMO_PLUGIN"); env && *env) return {env};
    {
        std::lock_guard lock(mutex);
        if (!chosen_path.empty()) return {chosen_path};
    }
    std::vector<std::string> out;
    const auto add = [&](const fs::path& p) {
        const std::string s = p.lexically_normal().string();
        if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
    };
    if (const std::string dir = holder_dir(); !dir.empty()) {
        add(fs::path(dir) / TUNER_PLUGIN_REL_DIR / kFileName);
        add(fs::path(dir).parent_path() / kFileName);
    }
    add(fs::path(TUNER_PLUGIN_BUILD_DIR) / kFileName);
    add(fs::path(TUNER_PLUGIN_INSTALL_DIR) / kFileName);
    return out;
}

void set_pagmo_plugin_path(std::string path) {
    std::lock_guard lock(mutex);
    chosen_path = std::move(path);
}

std::string pagmo_plugin_path() {
    std::lock_guard lock(mutex);
    return loaded_path;
}

const pagmo_plugin::Api& pagmo_plugin_api(const std::string& user) {
    const std::vector<std::string> candidates = pagmo_plugin_candidates();
    std::lock_guard lock(mutex);
    if (loaded) return *loaded;
    std::string path = candidates.front();
    std::error_code ec;
    for (const auto& c : candidates)
        if (fs::exists(c, ec)) {
            path = c;
            break;
        }
    const auto fail = [&](const std::string& why) {
        std::string also;
        if (candidates.size() > 1 && !fs::exists(path, ec))
            also = fmt::format(" (looked in {})", fmt::join(candidates, ", "));
        return PluginError(
            fmt::format("{} needs the pagmo plug-in {}: {}{}", user, path, why, also));
    };
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        const char* e = dlerror();
        throw fail(e ? e : "dlopen failed");
    }
    // A refused file is closed again: the dynamic loader would otherwise hand the same object
    // back for that path, and a long-running process (tuner serve) would go on refusing a
    // plug-in that has since been put right.
    struct CloseUnlessKept {
        void* handle;
        bool keep = false;
        ~CloseUnlessKept() {
            if (!keep) dlclose(handle);
        }
    } guard{handle};
    dlerror();
    void* entry = dlsym(handle, pagmo_plugin::kEntryName);
    if (!entry) {
        const char* e = dlerror();
        throw fail(
            fmt::format("not a pagmo plug-in of pendulum-tuner ({})", e ? e : "no entry point"));
    }
    const auto* api = reinterpret_cast<const pagmo_plugin::Api* (*)()>(entry)();
    if (!api || api->abi != pagmo_plugin::kAbi)
        throw fail(
            fmt::format("plug-in interface {}, this program needs {}: reinstall both from "
                        "one build",
                        api ? api->abi : 0, pagmo_plugin::kAbi));
    if (!api->build_id || std::strcmp(api->build_id, TUNER_PLUGIN_BUILD_ID) != 0)
        throw fail(
            fmt::format("made by another build ({}; this program: {}): reinstall both "
                        "from one build",
                        api->build_id ? api->build_id : "none", TUNER_PLUGIN_BUILD_ID));
    guard.keep = true;
    loaded = api;
    loaded_path = path;
    return *loaded;
}

}  // namespace opt
