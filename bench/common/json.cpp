#include "plumb/bench/json.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <stdexcept>

namespace plumb::bench {

std::string json_quote(std::string_view text) {
    std::string out;
    out.reserve(text.size() + 2);
    out.push_back('"');
    for (const char c : text) {
        switch (c) {
            case '"':
                out += "\\\"";
                break;
            case '\\':
                out += "\\\\";
                break;
            case '\b':
                out += "\\b";
                break;
            case '\f':
                out += "\\f";
                break;
            case '\n':
                out += "\\n";
                break;
            case '\r':
                out += "\\r";
                break;
            case '\t':
                out += "\\t";
                break;
            default:
                if (static_cast<unsigned char>(c) < 0x20) {
                    char hex[8];
                    std::snprintf(hex, sizeof(hex), "\\u%04x", static_cast<unsigned>(c));
                    out += hex;
                } else {
                    out.push_back(c);
                }
        }
    }
    out.push_back('"');
    return out;
}

std::string json_number(double value) {
    if (!std::isfinite(value)) return "null";
    char text[32];
    // Whole numbers as integers ("100", not "1e+02"); below 2^53 every one is exact.
    if (value == std::trunc(value) && std::abs(value) < 9007199254740992.0) {
        std::snprintf(text, sizeof(text), "%.0f", value);
        return text;
    }
    // The shortest precision that reads back bit-exactly; 17 significant digits always do.
    for (int precision = 1; precision <= 17; ++precision) {
        std::snprintf(text, sizeof(text), "%.*g", precision, value);
        if (std::strtod(text, nullptr) == value) break;
    }
    return text;
}

// ---- writer ----

void JsonWriter::newline_indent(std::size_t depth) {
    if (indent_spaces_ <= 0) return;
    out_.push_back('\n');
    out_.append(depth * static_cast<std::size_t>(indent_spaces_), ' ');
}

void JsonWriter::before_value() {
    if (stack_.empty()) {
        if (has_root_) throw std::logic_error("JsonWriter: a second top-level value");
        has_root_ = true;
        return;
    }
    Level& top = stack_.back();
    if (top.frame == Frame::kObject) {
        if (!top.key_pending) throw std::logic_error("JsonWriter: object value without a key");
        top.key_pending = false;
        return;
    }
    if (!top.empty) out_.push_back(',');
    top.empty = false;
    newline_indent(stack_.size());
}

JsonWriter& JsonWriter::raw(const std::string& token) {
    before_value();
    out_ += token;
    if (complete() && indent_spaces_ > 0) out_.push_back('\n');
    return *this;
}

JsonWriter& JsonWriter::key(std::string_view name) {
    if (stack_.empty() || stack_.back().frame != Frame::kObject || stack_.back().key_pending) {
        throw std::logic_error("JsonWriter: key outside an object or twice in a row");
    }
    Level& top = stack_.back();
    if (!top.empty) out_.push_back(',');
    top.empty = false;
    top.key_pending = true;
    newline_indent(stack_.size());
    out_ += json_quote(name);
    out_ += indent_spaces_ > 0 ? ": " : ":";
    return *this;
}

JsonWriter& JsonWriter::begin_object() {
    before_value();
    out_.push_back('{');
    stack_.push_back({Frame::kObject});
    return *this;
}

JsonWriter& JsonWriter::begin_array() {
    before_value();
    out_.push_back('[');
    stack_.push_back({Frame::kArray});
    return *this;
}

JsonWriter& JsonWriter::close(Frame frame) {
    if (stack_.empty() || stack_.back().frame != frame || stack_.back().key_pending) {
        throw std::logic_error("JsonWriter: unbalanced end or a key without its value");
    }
    const bool was_empty = stack_.back().empty;
    stack_.pop_back();
    if (!was_empty) newline_indent(stack_.size());
    out_.push_back(frame == Frame::kObject ? '}' : ']');
    if (complete() && indent_spaces_ > 0) out_.push_back('\n');
    return *this;
}

JsonWriter& JsonWriter::end_object() { return close(Frame::kObject); }
JsonWriter& JsonWriter::end_array() { return close(Frame::kArray); }
JsonWriter& JsonWriter::value(std::string_view text) { return raw(json_quote(text)); }
JsonWriter& JsonWriter::value(double number) { return raw(json_number(number)); }
JsonWriter& JsonWriter::value(bool flag) { return raw(flag ? "true" : "false"); }
JsonWriter& JsonWriter::null() { return raw("null"); }

// ---- reader ----

const JsonValue* JsonValue::find(std::string_view name) const {
    for (const auto& [key, member] : object) {
        if (key == name) return &member;
    }
    return nullptr;
}

namespace {

class Parser {
  public:
    explicit Parser(std::string_view text) : text_(text) {}

    io::Expected<JsonValue> parse_document() {
        JsonValue root;
        skip_space();
        if (!parse_value(&root, 0)) return io::Error{error_};
        skip_space();
        if (pos_ != text_.size()) return fail_error("unexpected text after the value");
        return root;
    }

  private:
    io::Error fail_error(const std::string& what) {
        return io::Error{"JSON: " + what + " at byte " + std::to_string(pos_)};
    }
    bool fail(const std::string& what) {
        error_ = fail_error(what).message;
        return false;
    }

    void skip_space() {
        while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t' ||
                                       text_[pos_] == '\n' || text_[pos_] == '\r')) {
            ++pos_;
        }
    }

    bool literal(std::string_view word) {
        if (text_.substr(pos_, word.size()) != word) return fail("invalid literal");
        pos_ += word.size();
        return true;
    }

    bool parse_value(JsonValue* v, int depth) {
        if (depth > kMaxJsonDepth) return fail("nesting too deep");
        if (pos_ >= text_.size()) return fail("unexpected end of text");
        const char c = text_[pos_];
        switch (c) {
            case '{':
                return parse_object(v, depth);
            case '[':
                return parse_array(v, depth);
            case '"':
                v->type = JsonValue::Type::kString;
                return parse_string(&v->string);
            case 't':
                v->type = JsonValue::Type::kBool;
                v->boolean = true;
                return literal("true");
            case 'f':
                v->type = JsonValue::Type::kBool;
                v->boolean = false;
                return literal("false");
            case 'n':
                v->type = JsonValue::Type::kNull;
                return literal("null");
            default:
                v->type = JsonValue::Type::kNumber;
                return parse_number(&v->number);
        }
    }

    // Steps over c when it is the next character.
    bool consume(char c) {
        if (pos_ >= text_.size() || text_[pos_] != c) return false;
        ++pos_;
        return true;
    }

    // Steps into an object or array (at its opening character); true when it closes at once.
    bool open_container(JsonValue* v, JsonValue::Type type, char close) {
        v->type = type;
        ++pos_;
        skip_space();
        return consume(close);
    }

    bool parse_object(JsonValue* v, int depth) {
        if (open_container(v, JsonValue::Type::kObject, '}')) return true;  // empty
        while (true) {
            skip_space();
            if (pos_ >= text_.size() || text_[pos_] != '"') return fail("expected a member name");
            std::string name;
            if (!parse_string(&name)) return false;
            skip_space();
            if (!consume(':')) return fail("expected ':'");
            skip_space();
            JsonValue member;
            if (!parse_value(&member, depth + 1)) return false;
            v->object.emplace_back(std::move(name), std::move(member));
            skip_space();
            if (consume(',')) continue;
            if (consume('}')) return true;
            return fail("expected ',' or '}'");
        }
    }

    bool parse_array(JsonValue* v, int depth) {
        if (open_container(v, JsonValue::Type::kArray, ']')) return true;  // empty
        while (true) {
            skip_space();
            JsonValue element;
            if (!parse_value(&element, depth + 1)) return false;
            v->array.push_back(std::move(element));
            skip_space();
            if (consume(',')) continue;
            if (consume(']')) return true;
            return fail("expected ',' or ']'");
        }
    }

    bool hex4(unsigned* code) {
        if (pos_ + 4 > text_.size()) return fail("truncated \\u escape");
        unsigned value = 0;
        for (int i = 0; i < 4; ++i) {
            const char h = text_[pos_++];
            value <<= 4U;
            if (h >= '0' && h <= '9') {
                value |= static_cast<unsigned>(h - '0');
            } else if (h >= 'a' && h <= 'f') {
                value |= static_cast<unsigned>(h - 'a' + 10);
            } else if (h >= 'A' && h <= 'F') {
                value |= static_cast<unsigned>(h - 'A' + 10);
            } else {
                return fail("bad hex digit in \\u escape");
            }
        }
        *code = value;
        return true;
    }

    static void append_utf8(unsigned cp, std::string* out) {
        if (cp < 0x80) {
            out->push_back(static_cast<char>(cp));
        } else if (cp < 0x800) {
            out->push_back(static_cast<char>(0xC0 | (cp >> 6)));
            out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
        } else if (cp < 0x10000) {
            out->push_back(static_cast<char>(0xE0 | (cp >> 12)));
            out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
            out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
        } else {
            out->push_back(static_cast<char>(0xF0 | (cp >> 18)));
            out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
            out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
            out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
        }
    }

    bool parse_string(std::string* out) {
        ++pos_;  // opening quote
        while (true) {
            if (pos_ >= text_.size()) return fail("unterminated string");
            const char c = text_[pos_++];
            if (c == '"') return true;
            if (static_cast<unsigned char>(c) < 0x20) return fail("control character in string");
            if (c != '\\') {
                out->push_back(c);
                continue;
            }
            if (pos_ >= text_.size()) return fail("unterminated escape");
            const char e = text_[pos_++];
            if (e != 'u') {
                // The one-character escapes and what they stand for.
                static constexpr std::pair<char, char> kEscapes[] = {
                    {'"', '"'},  {'\\', '\\'}, {'/', '/'},  {'b', '\b'},
                    {'f', '\f'}, {'n', '\n'},  {'r', '\r'}, {'t', '\t'},
                };
                const auto* it = std::find_if(std::begin(kEscapes), std::end(kEscapes),
                                              [e](const auto& x) { return x.first == e; });
                if (it == std::end(kEscapes)) return fail("unknown escape");
                out->push_back(it->second);
                continue;
            }
            unsigned cp = 0;
            if (!hex4(&cp)) return false;
            if (cp >= 0xD800 && cp <= 0xDBFF) {
                // A high surrogate must be followed by its low half.
                unsigned low = 0;
                if (text_.substr(pos_, 2) != "\\u") return fail("lone high surrogate");
                pos_ += 2;
                if (!hex4(&low)) return false;
                if (low < 0xDC00 || low > 0xDFFF) return fail("bad low surrogate");
                cp = 0x10000 + ((cp - 0xD800) << 10U) + (low - 0xDC00);
            } else if (cp >= 0xDC00 && cp <= 0xDFFF) {
                return fail("lone low surrogate");
            }
            append_utf8(cp, out);
        }
    }

    bool parse_number(double* number) {
        // Validate the RFC 8259 grammar first: strtod alone would accept "inf", hex and "+1".
        const std::size_t start = pos_;
        auto digits = [&] {
            const std::size_t from = pos_;
            while (pos_ < text_.size() && text_[pos_] >= '0' && text_[pos_] <= '9') ++pos_;
            return pos_ > from;
        };
        if (pos_ < text_.size() && text_[pos_] == '-') ++pos_;
        if (pos_ < text_.size() && text_[pos_] == '0') {
            ++pos_;
        } else if (!digits()) {
            return fail("invalid value");
        }
        if (pos_ < text_.size() && text_[pos_] == '.') {
            ++pos_;
            if (!digits()) return fail("digits expected after '.'");
        }
        if (pos_ < text_.size() && (text_[pos_] == 'e' || text_[pos_] == 'E')) {
            ++pos_;
            if (pos_ < text_.size() && (text_[pos_] == '+' || text_[pos_] == '-')) ++pos_;
            if (!digits()) return fail("digits expected in exponent");
        }
        const std::string token(text_.substr(start, pos_ - start));
        errno = 0;
        *number = std::strtod(token.c_str(), nullptr);
        if (errno == ERANGE && std::isinf(*number)) return fail("number out of range");
        return true;
    }

    std::string_view text_;
    std::size_t pos_ = 0;
    std::string error_;
};

}  // namespace

io::Expected<JsonValue> parse_json(std::string_view text) { return Parser(text).parse_document(); }

}  // namespace plumb::bench
