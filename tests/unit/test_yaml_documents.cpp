// The YAML reader: one document per scenario (a second one after `---` is refused where it
// starts), and whole numbers written as floats (max_steps: 1e8, the documented default).
#include <gtest/gtest.h>

#include <string>

#include "dcoupling/io/input_error.hpp"
#include "dcoupling/scenario/yaml_reader.hpp"

using namespace dcoupling::io;
using namespace dcoupling::scenario;

namespace {

// The location of the refusal, or {"", -1, -1} when the text is accepted.
SourceLocation refusal(const std::string& text) {
  try {
    (void)load_yaml_text(text, "s.yaml");
  } catch (const InputError& e) {
    return e.where();
  }
  return {"", -1, -1};
}

}  // namespace

TEST(YamlDocuments, ASecondDocumentIsRefusedAtItsMarker) {
  const SourceLocation at = refusal("task: homing\nseed: 3\n---\ntask: formation\n");
  EXPECT_EQ(at.file, "s.yaml");
  EXPECT_EQ(at.line, 3);
  EXPECT_EQ(at.column, 1);
  // An empty second document is a second document too.
  EXPECT_EQ(refusal("task: homing\n---\n").line, 2);
  // A first `---`, after comments, starts the one document.
  EXPECT_EQ(refusal("# notes\n---\ntask: homing\n").line, -1);
  EXPECT_EQ(refusal("---\ntask: homing\n---\nseed: 1\n").line, 3);
  // `---` inside a value is no marker.
  EXPECT_EQ(refusal("description: \"a --- b\"\ntask: homing\n").line, -1);
  try {
    (void)load_yaml_text("a: 1\n---\nb: 2\n", "s.yaml");
    FAIL() << "accepted two documents";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "s.yaml:2:1: expected one YAML document, got a second one (after '---'); a scenario is one "
              "document: put each scenario in its own file");
  }
}

TEST(YamlDocuments, WholeNumbersMayBeWrittenAsFloats) {
  const YamlValue root = load_yaml_text("a: 1e8\nb: 100000000\nc: 2.5e3\nd: 1.5\ne: '7'\nf: 1e300\ng: -4\n");
  EXPECT_EQ(root.at("a").as_whole_number(), 100000000);
  EXPECT_EQ(root.at("b").as_whole_number(), 100000000);
  EXPECT_EQ(root.at("c").as_whole_number(), 2500);
  EXPECT_EQ(root.at("g").as_whole_number(), -4);
  EXPECT_THROW((void)root.at("d").as_whole_number(), InputError);
  EXPECT_THROW((void)root.at("e").as_whole_number(), InputError);  // quoted: text
  EXPECT_THROW((void)root.at("f").as_whole_number(), InputError);  // beyond 2^53: not exact
  EXPECT_THROW((void)root.at("a").as_integer(), InputError);       // the strict reader is unchanged
}
