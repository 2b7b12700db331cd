// The one error type of the core's checks: bindings.cpp turns it into Python's ValueError.
#pragma once

#include <stdexcept>
#include <string>

namespace adaptive {

// A bad input: `field` names it the way a Python caller spells it (e.g. "scene.lights[2].spot_cutoff").
class InputError : public std::invalid_argument {
public:
    InputError(const std::string& field, const std::string& problem)
        : std::invalid_argument(field + ": " + problem), field_(field) {}
    const std::string& field() const { return field_; }

private:
    std::string field_;
};

}  // namespace adaptive
