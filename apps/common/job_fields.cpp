#include "apps/common/job_fields.hpp"

#include <algorithm>
#include <iterator>

namespace pendulum::app {

const JobField* job_field(std::string_view name) {
    const auto* it = std::find_if(std::begin(kJobFields), std::end(kJobFields),
                                  [&](const JobField& f) { return f.name == name; });
    return it == std::end(kJobFields) ? nullptr : it;
}

const JobField* job_field_of_flag(std::string_view flag) {
    const auto* it = std::find_if(std::begin(kJobFields), std::end(kJobFields),
                                  [&](const JobField& f) { return f.flag == flag; });
    return it == std::end(kJobFields) ? nullptr : it;
}

const JobField& job_field_entry(std::string_view name) {
    const JobField* f = job_field(name);
    if (!f) throw std::logic_error("not a job field: " + std::string(name));
    return *f;
}

std::string job_flag(std::string_view name) { return std::string(job_field_entry(name).flag); }

std::string FieldError::flag_message() const {
    const JobField* f = job_field(field_);
    return (f ? std::string(f->flag) : field_) + ": " + problem_;
}

}  // namespace pendulum::app
