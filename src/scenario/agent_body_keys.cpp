#include "agent_body_keys.hpp"

#include <nlohmann/json.hpp>
#include <ostream>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "scenario_fields.hpp"

namespace dcoupling::scenario {
namespace {

void parse_max_speed(double& max_speed, const YamlValue& value) {
  if (const auto v = value.find("max_speed")) max_speed = v->as_number_at_least(0.0, false);
}
void check_max_speed(double max_speed, std::ostream& os) {
  if (std::isfinite(max_speed)) os << ", max_speed " << max_speed;
}
nlohmann::json limit_json(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// Each body gives: key_docs (its agent_model keys besides dynamics, in the order messages list
// them, with their documentation: the one list of its keys), parse_keys (those keys into the
// body, located errors), has_heading (whether an agent may give a `heading`), write_summary
// (summary.json's agent_model) and write_check (`check`'s line after the name).

KeyDoc doc(std::string_view key, std::string type, std::string default_value, std::string meaning,
           std::string value) {
  return {"agent_model." + std::string(key),
          std::move(type),
          std::move(default_value),
          std::move(meaning),
          false,
          std::move(value)};
}
KeyDoc max_speed_doc(std::string meaning) {
  return doc("max_speed", "number > 0", "none", std::move(meaning), "1.5");
}

// ---- single-integrator: max_speed ----

std::vector<KeyDoc> key_docs(const SingleIntegratorBody&) { return {max_speed_doc("limit on \\|u\\|")}; }
void parse_keys(SingleIntegratorBody& b, const YamlValue& value, int) { parse_max_speed(b.max_speed, value); }
bool has_heading(const SingleIntegratorBody&) { return false; }
void write_summary(const SingleIntegratorBody&, nlohmann::json&) {}
void write_check(const SingleIntegratorBody& b, std::ostream& os) { check_max_speed(b.max_speed, os); }

// ---- double-integrator: damping D (required), max_speed ----

std::vector<KeyDoc> key_docs(const DoubleIntegratorBody&) {
  return {doc("damping", "number d (D = d I) or n x n matrix", "required",
              "D of v' = u - D v (u: the commanded acceleration)", "3"),
          max_speed_doc("limit on \\|v\\|, after each step")};
}
void parse_keys(DoubleIntegratorBody& b, const YamlValue& value, int n) {
  b.damping =
      parse_gain(value.at("damping"), n);  // required: the loop hangs on it (0 is allowed, written out)
  parse_max_speed(b.max_speed, value);
}
bool has_heading(const DoubleIntegratorBody&) { return false; }
void write_summary(const DoubleIntegratorBody& b, nlohmann::json& out) {
  out["damping"] = matrix_rows(b.damping);
}
void write_check(const DoubleIntegratorBody& b, std::ostream& os) { check_max_speed(b.max_speed, os); }

// ---- unicycle (2-D): offset ℓ (required), max_speed, max_turn_rate ----

std::vector<KeyDoc> key_docs(const UnicycleBody&) {
  return {
      doc("offset", "number > 0", "required",
          "l of the ranging point p = (x, y) + l (cos theta, sin theta) ahead of the axle (2-D only)", "0.2"),
      max_speed_doc("limit on the linear speed \\|s\\|"),
      doc("max_turn_rate", "number > 0 (rad/s)", "none", "\\|omega\\| limit", "3")};
}
void parse_keys(UnicycleBody& b, const YamlValue& value, int n) {
  if (n != 2)
    value.at("dynamics")
        .fail_message("the unicycle moves in the plane: expected a 2-D scenario, got " + value_text(n) +
                      "-D");
  b.offset = value.at("offset").as_number_at_least(0.0, false);
  parse_max_speed(b.max_speed, value);
  if (const auto v = value.find("max_turn_rate")) b.max_turn_rate = v->as_number_at_least(0.0, false);
}
bool has_heading(const UnicycleBody&) { return true; }
void write_summary(const UnicycleBody& b, nlohmann::json& out) {
  out["offset"] = b.offset;
  out["max_turn_rate"] = limit_json(b.max_turn_rate);
}
void write_check(const UnicycleBody& b, std::ostream& os) {
  os << ", offset " << b.offset;
  check_max_speed(b.max_speed, os);
  if (std::isfinite(b.max_turn_rate)) os << ", max_turn_rate " << b.max_turn_rate;
}

// A body's keys (without "agent_model."), from its docs; kept for the program's lifetime.
template <class Body>
const std::vector<std::string_view>& keys(const Body&) {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const KeyDoc& d : key_docs(Body{})) out.push_back(d.path.substr(d.path.find('.') + 1));
    return out;
  }();
  static const std::vector<std::string_view> views(names.begin(), names.end());
  return views;
}

// ---- over the list (AgentBodyVariant) ----

template <class F, std::size_t... I>
void for_each_body(F&& f, std::index_sequence<I...>) {
  (f(std::variant_alternative_t<I, AgentBodyVariant>{}), ...);
}
template <class F>
void for_each_body(F&& f) {
  for_each_body(f, std::make_index_sequence<std::variant_size_v<AgentBodyVariant>>{});
}

// Every body's keys, each body's order kept (a key new to the list goes before the next key of
// its body already listed): dynamics, damping, offset, max_speed, max_turn_rate.
std::vector<std::string_view> all_keys() {
  std::vector<std::string_view> out;
  for_each_body([&out](const auto& body) {
    const std::vector<std::string_view>& own = keys(body);
    for (std::size_t i = 0; i < own.size(); ++i) {
      if (std::find(out.begin(), out.end(), own[i]) != out.end()) continue;
      auto at = out.end();
      for (std::size_t j = i + 1; j < own.size() && at == out.end(); ++j)
        at = std::find(out.begin(), out.end(), own[j]);
      out.insert(at, own[i]);
    }
  });
  out.insert(out.begin(), "dynamics");
  return out;
}

// The first body (in list order) whose keys hold `key`.
std::string_view owner_of(std::string_view key) {
  std::string_view owner;
  for_each_body([&](const auto& body) {
    const std::vector<std::string_view>& own = keys(body);
    if (owner.empty() && std::find(own.begin(), own.end(), key) != own.end())
      owner = std::decay_t<decltype(body)>::name;
  });
  return owner;
}

}  // namespace

std::vector<OwnedKeyDocs> agent_body_key_docs() {
  std::vector<OwnedKeyDocs> docs;
  for_each_body([&docs](const auto& body) {
    docs.push_back({std::decay_t<decltype(body)>::name, key_docs(body)});
  });
  return docs;
}

AgentModel parse_agent_model(const YamlValue& value, int n) {
  const std::vector<std::string_view> allowed = all_keys();
  if (!value.is_map()) {
    std::string list;
    for (const auto key : allowed) list += (list.empty() ? "" : ", ") + std::string(key);
    value.fail("a mapping {" + list + "}");
  }
  value.expect_keys(allowed);
  AgentModel model;  // the first body: single-integrator
  const auto dynamics = value.find("dynamics");
  if (dynamics) model.body = alternative_named<AgentBodyVariant>(dynamics->as_choice(body_names()));
  const std::string named = "dynamics: " + std::string(model.name()) + (dynamics ? "" : " (the default)");
  // A key another body reads would be silently ignored: say which body it belongs to.
  const std::vector<std::string_view>& own =
      std::visit([](const auto& b) -> const std::vector<std::string_view>& { return keys(b); }, model.body);
  for (const auto key : allowed) {
    const auto v = value.find(key);
    if (!v || key == "dynamics" || std::find(own.begin(), own.end(), key) != own.end()) continue;
    v->fail_message("'" + std::string(key) + "' belongs to dynamics: " + std::string(owner_of(key)) +
                    ", not " + named);
  }
  std::visit([&](auto& b) { parse_keys(b, value, n); }, model.body);
  try {
    model.validate(n);
  } catch (const InvalidInput& e) {
    value.fail_message(e.what());
  }
  return model;
}

std::optional<double> parse_heading(const std::optional<YamlValue>& value, const AgentModel& model) {
  if (!value) return std::nullopt;
  if (!body_has_heading(model)) {
    std::string with;
    for_each_body([&](const auto& body) {
      if (with.empty() && has_heading(body)) with = std::decay_t<decltype(body)>::name;
    });
    value->fail_message("a heading belongs to agent_model.dynamics: " + with + ", not " +
                        std::string(model.name()));
  }
  return value->as_number() * (std::numbers::pi / 180.0);
}

bool body_has_heading(const AgentModel& model) {
  return std::visit([](const auto& b) { return has_heading(b); }, model.body);
}

nlohmann::json agent_model_json(const AgentModel& model) {
  nlohmann::json out{{"dynamics", std::string(model.name())}, {"max_speed", limit_json(model.max_speed())}};
  std::visit([&out](const auto& b) { write_summary(b, out); }, model.body);
  return out;
}

void write_agent_model_check(const AgentModel& model, std::ostream& os) {
  os << "  agent model " << model.name();
  std::visit([&os](const auto& b) { write_check(b, os); }, model.body);
  os << "\n    prediction: " << model.prediction_note() << "\n";
}

}  // namespace dcoupling::scenario
