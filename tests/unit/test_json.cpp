// fluidbed-test: ranks=1 timeout=60 labels=io
// The JSON writer of the run summary (include/fluidbed/core/json.hpp), read back by an independent parser:
// Python's json module, the one the tools use. Every kind of value, the escapes, doubles that must come back as
// the same double, non-finite numbers (null: JSON has none), nesting, key order, pretty and compact forms.
#include <cmath>
#include <fstream>
#include <limits>
#include <string>

#include "fluidbed/core/json.hpp"
#include "run_case.hpp"
#include "test_util.hpp"

using fb::json::Value;

namespace {

Value sample() {
  Value doc = Value::object();
  doc.set("null", Value());
  doc.set("yes", true).set("no", false);
  doc.set("int", 42).set("negative", -7L).set("big", 9007199254740993LL); // 2^53 + 1: not a double
  doc.set("tenth", 0.1).set("third", 1.0 / 3.0).set("tiny", 4.9406564584124654e-324).set("huge", 1.7976931348623157e308);
  doc.set("three", 3.0).set("minus_zero", -0.0).set("avogadro", 6.02214076e23);
  doc.set("nan", std::numeric_limits<double>::quiet_NaN()).set("inf", std::numeric_limits<double>::infinity());
  doc.set("text", "quote \" backslash \\ slash / newline \n tab \t cr \r bell \x07 unit-sep \x1f end");
  doc.set("utf8", "\xce\x94p / (W - B) \xe2\x89\x88 1, \xc3\xa9");
  doc.set("empty_string", "");
  doc.set("empty_array", Value::array()).set("empty_object", Value::object());
  doc.set("array", Value::array({1, 2.5, "three", Value(), Value::array({true})}));
  Value inner;
  inner.set("DEM", Value::object().set("avg_s", 1.25).set("max_s", 1.5));
  inner.set("Gas", Value::object().set("avg_s", 0.5));
  doc.set("stages", inner);
  doc.set("int", 43); // a repeated key replaces the value where it stands
  return doc;
}

// Parses `path` with Python and checks every value; prints what differs. Returns the exit status.
int check_with_python(const std::string &path, std::string *out) {
  const std::string script = fb::testing::scratch_dir("json") + "/check.py";
  std::ofstream(script) << R"PY(
import json, math, sys
text = open(sys.argv[1], encoding="utf-8").read()
d = json.loads(text)
want = {
    "null": None, "yes": True, "no": False, "int": 43, "negative": -7, "big": 9007199254740993,
    "tenth": 0.1, "three": 3.0, "third": 1.0 / 3.0, "tiny": 5e-324, "huge": 1.7976931348623157e308, "avogadro": 6.02214076e23,
    "nan": None, "inf": None,
    "text": "quote \" backslash \\ slash / newline \n tab \t cr \r bell \x07 unit-sep \x1f end",
    "utf8": "\u0394p / (W - B) \u2248 1, \u00e9", "empty_string": "", "empty_array": [], "empty_object": {},
    "array": [1, 2.5, "three", None, [True]],
    "stages": {"DEM": {"avg_s": 1.25, "max_s": 1.5}, "Gas": {"avg_s": 0.5}},
}
bad = [k for k in want if k not in d or d[k] != want[k] or type(d[k]) is not type(want[k])]
if math.copysign(1.0, d["minus_zero"]) != -1.0 or d["minus_zero"] != 0.0: bad.append("minus_zero")
order = ["null", "yes", "no", "int", "negative", "big", "tenth"]
if list(d)[:len(order)] != order: bad.append("key order %s" % list(d)[:len(order)])
if isinstance(d.get("int"), bool): bad.append("int parsed as bool")
print("bad:", bad if bad else "none")
sys.exit(1 if bad else 0)
)PY";
  return fb::testing::run_shell("python3 '" + script + "' '" + path + "'", out);
}

} // namespace

TEST(Json, PrettyDocumentParsesBackExactly) {
  const std::string path = fb::testing::scratch_dir("json") + "/pretty.json";
  const std::string text = sample().dump(2);
  std::ofstream(path) << text;
  std::string out;
  EXPECT_EQ(check_with_python(path, &out), 0) << out << "\n" << text;
  EXPECT_NE(text.find("\n  \"yes\": true,"), std::string::npos) << text; // two spaces per level
  EXPECT_EQ(text.back(), '\n');
}

TEST(Json, CompactDocumentParsesBackExactly) {
  const std::string path = fb::testing::scratch_dir("json") + "/compact.json";
  const std::string text = sample().dump(0);
  std::ofstream(path) << text;
  std::string out;
  EXPECT_EQ(check_with_python(path, &out), 0) << out << "\n" << text;
  EXPECT_EQ(text.find('\n'), std::string::npos) << "one line: " << text;
}

TEST(Json, QuoteEscapesWhatJsonRequires) {
  EXPECT_EQ(fb::json::quote("a\"b\\c"), "\"a\\\"b\\\\c\"");
  EXPECT_EQ(fb::json::quote(std::string("\x01\n", 2)), "\"\\u0001\\n\"");
  EXPECT_EQ(fb::json::quote(std::string("nul\0x", 5)), "\"nul\\u0000x\"");
  EXPECT_EQ(Value(std::numeric_limits<double>::quiet_NaN()).dump(0), "null");
  EXPECT_EQ(Value(0.1).dump(0), "0.10000000000000001"); // 17 digits: the same double when read back
  EXPECT_EQ(Value(3).dump(0), "3");
  EXPECT_EQ(Value(3.0).dump(0), "3.0"); // a real stays a real for the reader
  EXPECT_EQ(Value(-0.0).dump(0), "-0.0");
  EXPECT_EQ(Value(1e300).dump(0), "1.0000000000000001e+300");
  EXPECT_EQ(Value::object().dump(0), "{}");
}
