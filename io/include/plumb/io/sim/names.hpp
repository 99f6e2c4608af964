// Names of the simulator's (and its bag writer's) option enums: one table per enum, read by
// both to_string() and parse_*(), so a name cannot be added to one direction and forgotten in
// the other.
#pragma once

#include <cstddef>
#include <string>
#include <utility>

#include "plumb/io/expected.hpp"

namespace plumb::sim {

template <class E, std::size_t N>
using NameTable = std::pair<E, const char*>[N];

// The name of `value`, "?" when the table lacks it.
template <class E, std::size_t N>
const char* name_of(const NameTable<E, N>& table, E value) {
    for (const auto& [v, name] : table) {
        if (v == value) return name;
    }
    return "?";
}

// The value named `name`, else "unknown WHAT 'name' (a | b | c)".
template <class E, std::size_t N>
io::Expected<E> parse_name(const NameTable<E, N>& table, const std::string& name,
                           const char* what) {
    std::string names;
    for (const auto& [v, n] : table) {
        if (name == n) return v;
        names += (names.empty() ? "" : " | ") + std::string(n);
    }
    return io::Error{"unknown " + std::string(what) + " '" + name + "' (" + names + ")"};
}

}  // namespace plumb::sim
