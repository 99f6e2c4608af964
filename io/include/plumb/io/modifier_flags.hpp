// The stream modifiers' command-line form, one parser for every tool that takes them
// (`plumb replay`, `plumbd`): --start-offset-s T, --dropout G/P[@O], --dropout-legacy,
// --range-cap R, --fov-deg D.
#pragma once

#include <string_view>

#include "plumb/io/expected.hpp"
#include "plumb/io/modifiers.hpp"

namespace plumb::io {

enum class ModifierFlag { kNone, kTakesValue, kSwitch };

// Whether `flag` is a modifier option and whether it takes a value.
ModifierFlag modifier_flag(std::string_view flag);

// Applies one option to `spec`; `value` is ignored for a switch. The error names the option.
Status apply_modifier_flag(std::string_view flag, std::string_view value, ModifierSpec* spec);

// Usage lines for the options above.
extern const char* const kModifierFlagsHelp;

}  // namespace plumb::io
