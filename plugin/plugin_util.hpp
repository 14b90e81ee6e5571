#pragma once
// What the plug-in's two halves share (plugin/pagmo_single.cpp, plugin/pagmo_pareto.cpp).
#include <algorithm>
#include <cstddef>
#include <cstring>

#include "optimizers/pagmo_plugin.hpp"

namespace tuner_pagmo {

// Copies `text` into the caller's buffer, cut to fit, always terminated.
inline void copy_message(const char* text, char* out, std::size_t size) {
    if (!out || size == 0) return;
    const std::size_t n = std::min(std::strlen(text), size - 1);
    std::memcpy(out, text, n);
    out[n] = '\0';
}

int run_single(const opt::pagmo_plugin::SingleRun* run, const opt::pagmo_plugin::SingleHost* host,
               char* message, std::size_t message_size);
int run_pareto(const opt::pagmo_plugin::ParetoRun* run, const opt::pagmo_plugin::ParetoHost* host,
               opt::pagmo_plugin::ParetoOutcome* outcome, char* message, std::size_t message_size);

}  // namespace tuner_pagmo
