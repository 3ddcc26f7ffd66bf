// The JSON mapping: duplicate keys, syntax errors, unknown keys, ranges; each message exact.
#include "io/json_reader.hpp"

#include <catch2/catch.hpp>

using namespace ffr;
using namespace ffr::io;

TEST_CASE("duplicate keys are refused with their pointer", "[io]") {
  REQUIRE_THROWS_WITH(parse_json_text(R"({"a": {"b": [1, {"c": 1, "c": 2}]}})", "f.json"),
                      "f.json: /a/b/1/c: duplicate key \"c\"; expected each key once per object");
  REQUIRE_THROWS_WITH(parse_json_text(R"({"x": 1, "x": 1})", "f.json"),
                      "f.json: /x: duplicate key \"x\"; expected each key once per object");
}

TEST_CASE("syntax errors name line and column", "[io]") {
  REQUIRE_THROWS_WITH(parse_json_text("{\n  \"a\": 1,\n}", "f.json"),
                      Catch::StartsWith("f.json: not valid JSON: parse error at line 3, column 1"));
  REQUIRE_THROWS_WITH(parse_json_text(R"({"a": NaN})", "f.json"),
                      Catch::StartsWith("f.json: not valid JSON: parse error at line 1"));
}

TEST_CASE("typed access names file, pointer, value and expectation", "[io]") {
  const Json j = parse_json_text(R"({"h": -2, "s": "x", "o": {"k": 1}})", "g.json");
  const JsonView v(j, "g.json");
  REQUIRE_THROWS_WITH(v.number("h", Range::positive(), "s"),
                      "g.json: /h: got -2; expected a number > 0 (s)");
  REQUIRE_THROWS_WITH(v.number("s", Range::closed(0, 1), ""),
                      "g.json: /s: got \"x\"; expected a number in [0, 1]");
  REQUIRE_THROWS_WITH(v.number("m", Range::positive(), "GW"),
                      "g.json: /: missing required key \"m\" (a number > 0, GW)");
  REQUIRE_THROWS_WITH(v.find("o")->expect_object({"j"}),
                      "g.json: /o/k: unknown key \"k\"; expected one of: j, note");
  CHECK(v.number_or("absent", 3.5, Range::positive(), "") == 3.5);
  CHECK(Range::open(0, 1).describe() == "in (0, 1)");
  CHECK_FALSE(Range::positive().contains(0.0));
}

// Keys reach messages in pointers and quotes; a line break in one (the JSON escape \n) would
// split the message (the fuzz targets' one-line check, docs/fuzzing.md).
TEST_CASE("keys with control characters stay on one line in messages", "[io]") {
  CHECK(pointer_escape("a\nb/c~d\x1f") == "a\\nb~1c~0d\\u001f");
  REQUIRE_THROWS_WITH(parse_json_text("{\"a\\r\\nb\": 1, \"a\\r\\nb\": 2}", "f.json"),
                      "f.json: /a\\r\\nb: duplicate key \"a\\r\\nb\"; expected each key once per "
                      "object");
  const Json j = parse_json_text("{\"o\": {\"k\\nl\": 1, \"q\\\"\": 2}}", "g.json");
  const JsonView v(j, "g.json");
  REQUIRE_THROWS_WITH(v.find("o")->expect_object({"q\""}),
                      "g.json: /o/k\\nl: unknown key \"k\\nl\"; expected one of: q\", note");
  // A key the reader asks for by a name read from another file (a region of controller.json).
  REQUIRE_THROWS_WITH(v.find("o")->number("West\nern", Range::any(), ""),
                      "g.json: /o: missing required key \"West\\nern\" (a number finite)");
}
