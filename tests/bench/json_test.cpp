#include "plumb/bench/json.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace plumb::bench {
namespace {

TEST(Json, QuoteEscapesSpecialAndControlCharacters) {
    EXPECT_EQ(json_quote("plain"), "\"plain\"");
    EXPECT_EQ(json_quote("a\"b\\c"), "\"a\\\"b\\\\c\"");
    EXPECT_EQ(json_quote("\n\t\r\b\f"), "\"\\n\\t\\r\\b\\f\"");
    EXPECT_EQ(json_quote(std::string("\x01\x1f", 2)), "\"\\u0001\\u001f\"");
    EXPECT_EQ(json_quote(std::string("nul\0byte", 8)), "\"nul\\u0000byte\"");
    EXPECT_EQ(json_quote("/slash stays"), "\"/slash stays\"");
    EXPECT_EQ(json_quote("\xc3\xa9t\xc3\xa9"), "\"\xc3\xa9t\xc3\xa9\"");  // UTF-8 passes through
}

TEST(Json, NumbersAreShortestRoundTrip) {
    EXPECT_EQ(json_number(0.1), "0.1");
    EXPECT_EQ(json_number(100.0), "100");
    EXPECT_EQ(json_number(-2.5), "-2.5");
    EXPECT_EQ(json_number(1e-5), "1e-05");
    EXPECT_EQ(json_number(1e300), "1e+300");
    EXPECT_EQ(json_number(1.0 / 3.0), "0.3333333333333333");
    EXPECT_EQ(json_number(0.1 + 0.2), "0.30000000000000004");
    EXPECT_EQ(json_number(std::numeric_limits<double>::quiet_NaN()), "null");
    EXPECT_EQ(json_number(std::numeric_limits<double>::infinity()), "null");
    EXPECT_EQ(json_number(-std::numeric_limits<double>::infinity()), "null");
    EXPECT_EQ(std::signbit(std::strtod(json_number(-0.0).c_str(), nullptr)), true);

    std::mt19937_64 rng(3);
    for (int i = 0; i < 20000; ++i) {
        // Arbitrary bit patterns cover subnormals, huge and tiny exponents.
        std::uint64_t bits = rng();
        double v = 0.0;
        std::memcpy(&v, &bits, sizeof(v));
        if (!std::isfinite(v)) continue;
        const std::string text = json_number(v);
        const double back = std::strtod(text.c_str(), nullptr);
        ASSERT_EQ(std::memcmp(&back, &v, sizeof(v)), 0) << text;
        ASSERT_LE(text.size(), 24U) << text;
    }
}

TEST(Json, CompactWriter) {
    JsonWriter w;
    w.begin_object()
        .field("name", "run \"a\"")
        .field("pairs", std::size_t{785})
        .field("offset", -3)
        .field("rmse_m", 0.0134)
        .field("ok", true)
        .field("bad", std::numeric_limits<double>::quiet_NaN());
    w.key("empty").begin_array().end_array();
    w.key("nested").begin_object().key("list").begin_array().value(1.5).null().value(false);
    w.end_array().end_object();
    EXPECT_FALSE(w.complete());
    w.end_object();
    EXPECT_TRUE(w.complete());
    EXPECT_EQ(w.str(),
              "{\"name\":\"run \\\"a\\\"\",\"pairs\":785,\"offset\":-3,\"rmse_m\":0.0134,"
              "\"ok\":true,\"bad\":null,\"empty\":[],\"nested\":{\"list\":[1.5,null,false]}}");
}

TEST(Json, IndentedWriter) {
    JsonWriter w(2);
    w.begin_object().field("a", 1).key("b").begin_array().value(2).value("x").end_array();
    w.key("c").begin_object().end_object().end_object();
    EXPECT_EQ(w.str(), "{\n  \"a\": 1,\n  \"b\": [\n    2,\n    \"x\"\n  ],\n  \"c\": {}\n}\n");
}

TEST(Json, MisuseIsALogicError) {
    {
        JsonWriter w;
        w.begin_object();
        EXPECT_THROW(w.value(1), std::logic_error);  // no key
    }
    {
        JsonWriter w;
        w.begin_array();
        EXPECT_THROW(w.key("k"), std::logic_error);  // key in an array
        EXPECT_THROW(w.end_object(), std::logic_error);
    }
    {
        JsonWriter w;
        w.value(1);
        EXPECT_THROW(w.value(2), std::logic_error);  // second top-level value
    }
    {
        JsonWriter w;
        w.begin_object().key("k");
        EXPECT_THROW(w.end_object(), std::logic_error);  // key without value
    }
}

TEST(Json, ParsesWhatItWrites) {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1e6, 1e6);
    std::vector<double> numbers;
    JsonWriter w(4);
    w.begin_object();
    w.field("text", std::string("quote \" backslash \\ newline \n tab \t ctl \x02 end"));
    w.key("numbers").begin_array();
    for (int i = 0; i < 500; ++i) {
        numbers.push_back(u(rng) * std::pow(10.0, static_cast<int>(rng() % 40) - 20));
        w.value(numbers.back());
    }
    w.end_array();
    w.field("flag", false).field("none", std::numeric_limits<double>::infinity());
    w.end_object();

    const auto parsed = parse_json(w.str());
    ASSERT_TRUE(parsed.ok()) << parsed.error();
    ASSERT_TRUE(parsed->is_object());
    EXPECT_EQ(parsed->find("text")->string, "quote \" backslash \\ newline \n tab \t ctl \x02 end");
    const JsonValue* arr = parsed->find("numbers");
    ASSERT_NE(arr, nullptr);
    ASSERT_EQ(arr->array.size(), numbers.size());
    for (std::size_t i = 0; i < numbers.size(); ++i) {
        EXPECT_EQ(arr->array[i].number, numbers[i]) << i;  // bit-exact round trip
    }
    EXPECT_EQ(parsed->find("flag")->type, JsonValue::Type::kBool);
    EXPECT_FALSE(parsed->find("flag")->boolean);
    EXPECT_TRUE(parsed->find("none")->is_null());
    EXPECT_EQ(parsed->find("missing"), nullptr);
}

TEST(Json, ReaderDecodesEscapesAndUnicode) {
    const auto v = parse_json(R"( {"s": "a\/b\u00e9\ud83d\ude00\n", "n": -1.25e2, "z": 0} )");
    ASSERT_TRUE(v.ok()) << v.error();
    EXPECT_EQ(v->find("s")->string, "a/b\xc3\xa9\xf0\x9f\x98\x80\n");
    EXPECT_EQ(v->find("n")->number, -125.0);
    EXPECT_EQ(v->find("z")->number, 0.0);
}

TEST(Json, ReaderRejectsMalformedText) {
    const char* bad[] = {
        "",       "{",       "[1,]",        "{\"a\" 1}", "{\"a\":1,}", "01",
        "1.",     "-",       "+1",          "nan",       "Infinity",   "0x10",
        "\"open", "\"\\x\"", "\"\\ud83d\"", "[1] 2",     "tru",        "\"tab\there\"",
        "{1:2}",  "1e",      "1e999",
    };
    for (const char* text : bad) {
        const auto v = parse_json(text);
        EXPECT_FALSE(v.ok()) << "accepted: " << text;
        if (!v.ok()) {
            EXPECT_NE(v.error().find("at byte"), std::string::npos) << v.error();
        }
    }
    const auto where = parse_json("[1, 2, x]");
    ASSERT_FALSE(where.ok());
    EXPECT_EQ(where.error(), "JSON: invalid value at byte 7");
}

TEST(Json, ReaderLimitsNesting) {
    EXPECT_TRUE(parse_json(std::string(100, '[') + std::string(100, ']')).ok());
    const auto deep = parse_json(std::string(100000, '['));
    ASSERT_FALSE(deep.ok());
    EXPECT_NE(deep.error().find("nesting too deep"), std::string::npos);
}

}  // namespace
}  // namespace plumb::bench
