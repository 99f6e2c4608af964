// A tiny JSON writer for results and manifests (`plumb eval --json`, replay), and a minimal
// reader so tests and tools can check what was written. Numbers are written in the shortest
// form that reads back to the same double; NaN and infinities, which JSON lacks, become null.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "plumb/io/expected.hpp"

namespace plumb::bench {

// `"..."` with ", \, and control characters escaped. Bytes >= 0x80 pass through unchanged
// (UTF-8 text stays readable).
std::string json_quote(std::string_view text);
// Shortest %.{1..17}g form that round-trips through strtod; "null" when not finite.
std::string json_number(double value);

// Streaming writer: begin/end containers, key() before each value inside an object. Misuse
// (a value without its key, unbalanced ends) is a programming error and throws
// std::logic_error; nothing a user feeds in can trigger it.
class JsonWriter {
  public:
    // indent_spaces 0 writes one line; otherwise one member per line.
    explicit JsonWriter(int indent_spaces = 0) : indent_spaces_(indent_spaces) {}

    JsonWriter& begin_object();
    JsonWriter& end_object();
    JsonWriter& begin_array();
    JsonWriter& end_array();
    JsonWriter& key(std::string_view name);

    JsonWriter& value(std::string_view text);
    JsonWriter& value(const char* text) { return value(std::string_view(text)); }
    JsonWriter& value(const std::string& text) { return value(std::string_view(text)); }
    JsonWriter& value(double number);
    JsonWriter& value(bool flag);
    template <class T, std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool>, int> = 0>
    JsonWriter& value(T number) {
        if constexpr (std::is_signed_v<T>) {
            return raw(std::to_string(static_cast<long long>(number)));
        } else {
            return raw(std::to_string(static_cast<unsigned long long>(number)));
        }
    }
    JsonWriter& null();

    // key(name).value(v) in one call.
    template <class T>
    JsonWriter& field(std::string_view name, const T& v) {
        key(name);
        return value(v);
    }

    // True once the top-level value is written and every container closed.
    bool complete() const { return stack_.empty() && has_root_; }
    // The text so far; ends with a newline once complete() and indented.
    const std::string& str() const { return out_; }

  private:
    enum class Frame { kObject, kArray };
    struct Level {
        Frame frame;
        bool empty = true;
        bool key_pending = false;
    };
    JsonWriter& raw(const std::string& token);
    void before_value();
    void newline_indent(std::size_t depth);
    JsonWriter& close(Frame frame);

    int indent_spaces_;
    std::string out_;
    std::vector<Level> stack_;
    bool has_root_ = false;
};

// A parsed JSON value. Objects keep their member order; duplicate keys are kept, find() gives
// the first.
struct JsonValue {
    enum class Type { kNull, kBool, kNumber, kString, kArray, kObject };
    Type type = Type::kNull;
    bool boolean = false;
    double number = 0.0;
    std::string string;
    std::vector<JsonValue> array;
    std::vector<std::pair<std::string, JsonValue>> object;

    bool is_null() const { return type == Type::kNull; }
    bool is_number() const { return type == Type::kNumber; }
    bool is_string() const { return type == Type::kString; }
    bool is_object() const { return type == Type::kObject; }
    bool is_array() const { return type == Type::kArray; }
    // Member `name` of an object, or nullptr.
    const JsonValue* find(std::string_view name) const;
};

// Strict RFC 8259 text (one value, optional surrounding whitespace); errors give the byte
// offset. Nesting deeper than kMaxJsonDepth is refused rather than risking the stack.
io::Expected<JsonValue> parse_json(std::string_view text);
constexpr int kMaxJsonDepth = 256;

}  // namespace plumb::bench
