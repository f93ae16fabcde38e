// `dcoupling new homing|formation [--dimension 2|3] [--law distance-coupled|gradient]
//  [--out FILE] [--force]`: a scenario that runs as it is, every key set or commented out
// with its type, default and meaning. The key table below is the one source: it also
// prints the key tables of docs/scenarios.md (`dcoupling new --keys SECTION`), and a test
// checks that the document's generated blocks equal that output.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <set>
#include <string_view>
#include <utility>
#include <vector>

#include "command.hpp"
#include "dcoupling/control/formation_laws.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/scenario/scenario.hpp"

namespace dcoupling::cli {
namespace {

enum class Section { common, homing, formation };

struct KeyRow {
  Section section;
  std::vector<std::string> paths;            ///< keys with dots for nesting; several share one row
  std::string type, default_value, meaning;  ///< Markdown, as in docs/scenarios.md
  bool set = false;                          ///< in use in the templates (else commented out)
  std::string value2, value3;                ///< the template's value in 2-D / 3-D (value3 empty: as 2-D)
  bool doc_only = false;                     ///< a row of the document with no key of its own
  /// A law's key (scenario::formation_law_key_docs): the laws it belongs to, with the template's value
  /// under each; empty for the keys of every law.
  std::vector<std::pair<std::string, std::string>> law_values;

  bool applies_to(std::string_view law) const { return law_values.empty() || value_for(law); }
  const std::string* value_for(std::string_view law) const {
    for (const auto& [name, value] : law_values)
      if (name == law) return &value;
    return nullptr;
  }
};

KeyRow key(Section section, std::vector<std::string> paths, std::string type, std::string default_value,
           std::string meaning, bool set, std::string value2, std::string value3 = "",
           bool doc_only = false) {
  return {section,
          std::move(paths),
          std::move(type),
          std::move(default_value),
          std::move(meaning),
          set,
          std::move(value2),
          std::move(value3),
          doc_only,
          {}};
}

std::string joined(const std::vector<std::string>& parts, std::string_view separator,
                   std::string_view last_separator) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i)
    out.append(i == 0                  ? std::string_view()
               : i + 1 == parts.size() ? last_separator
                                       : separator)
        .append(parts[i]);
  return out;
}

std::vector<std::string> formation_law_names() {
  std::vector<std::string> names;
  for (const std::string_view name : law_names()) names.emplace_back(name);
  return names;
}

// The keys each owner (a law, a body) documents, merged: a key of several owners is one row.
// Rows keep every owner's order (a key new to the list goes before the next key of its owner
// already listed). A type several owners share is written once, else each owner's is named;
// the meanings follow the types' lead (the owners named once, in the type or in the meaning);
// a key of some owners says whose it is. `per_owner_values`: the row keeps each owner's
// template value (laws: the template is written for one law).
std::vector<KeyRow> owned_rows(Section section, const std::vector<scenario::OwnedKeyDocs>& owners,
                               bool per_owner_values) {
  struct Owned {
    std::string owner;
    scenario::KeyDoc doc;
  };
  std::vector<std::vector<Owned>> keys;  // one entry a path
  for (const scenario::OwnedKeyDocs& owned : owners)
    for (std::size_t i = 0; i < owned.keys.size(); ++i) {
      const auto path_is = [](const std::string& path) {
        return [&path](const std::vector<Owned>& k) { return k[0].doc.path == path; };
      };
      auto same = std::find_if(keys.begin(), keys.end(), path_is(owned.keys[i].path));
      if (same == keys.end()) {
        same = keys.end();
        for (std::size_t j = i + 1; j < owned.keys.size() && same == keys.end(); ++j)
          same = std::find_if(keys.begin(), keys.end(), path_is(owned.keys[j].path));
        same = keys.insert(same, std::vector<Owned>{});
      }
      same->push_back({std::string(owned.owner), owned.keys[i]});
    }
  const auto distinct = [](std::vector<std::string>& list, const std::string& item) {
    if (std::find(list.begin(), list.end(), item) == list.end()) list.push_back(item);
  };
  std::vector<KeyRow> rows;
  for (const auto& owned : keys) {
    std::vector<std::string> types, defaults, meanings, whose;
    for (const auto& [owner, doc] : owned) {
      distinct(types, doc.type);
      distinct(defaults, doc.default_value);
      distinct(meanings, doc.meaning);
      whose.push_back(owner);
    }
    const auto each = [&owned](std::string scenario::KeyDoc::*field, bool named) {
      std::vector<std::string> out;
      for (const auto& [owner, doc] : owned) out.push_back(named ? owner + ": " + doc.*field : doc.*field);
      return out;
    };
    std::string type = types[0], meaning = meanings[0];
    if (types.size() > 1) {  // each owner's type named, the meanings in the same order
      type = joined(each(&scenario::KeyDoc::type, true), "; ", "; ");
      meaning = joined(each(&scenario::KeyDoc::meaning, false), " or ", " or ");
    } else if (meanings.size() > 1) {
      meaning = joined(each(&scenario::KeyDoc::meaning, true), "; ", "; ");
    }
    if (owned.size() < owners.size()) meaning = joined(whose, ", ", " and ") + " only: " + meaning;
    KeyRow row = key(section, {owned[0].doc.path}, type, joined(defaults, "; ", "; "), meaning, false,
                     owned[0].doc.value);
    for (const auto& [owner, doc] : owned) {
      row.set = row.set || doc.set;
      if (per_owner_values) row.law_values.emplace_back(owner, doc.value);
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

// The row of a key that names one of `owners` (controller.law, agent_model.dynamics), the first
// being the default.
KeyRow choice_row(Section section, const std::string& path, const std::vector<scenario::OwnedKeyDocs>& owners,
                  std::string meaning, bool set) {
  std::vector<std::string> choices;
  for (const auto& owned : owners) choices.push_back("`" + std::string(owned.owner) + "`");
  return key(section, {path}, joined(choices, " \\| ", " \\| "), choices.front(), std::move(meaning), set,
             std::string(owners.front().owner));
}

// controller.law and every law's keys, from the law list.
std::vector<KeyRow> law_rows() {
  const auto laws = scenario::formation_law_key_docs();
  KeyRow law = choice_row(Section::formation, "controller.law", laws, "which law", true);
  for (const auto& owned : laws) law.law_values.emplace_back(owned.owner, owned.owner);
  std::vector<KeyRow> rows{law};
  for (KeyRow& row : owned_rows(Section::formation, laws, true)) rows.push_back(std::move(row));
  return rows;
}

// agent_model.dynamics and every body's keys, from the body list.
std::vector<KeyRow> body_rows() {
  const auto bodies = scenario::agent_body_key_docs();
  std::vector<KeyRow> rows{choice_row(Section::common, "agent_model.dynamics", bodies,
                                      "the agents' body (see Agent models); positions are always the ranging "
                                      "point's",
                                      false)};
  for (KeyRow& row : owned_rows(Section::common, bodies, false)) rows.push_back(std::move(row));
  return rows;
}

// Keys of both tasks: seed, simulation, noise, agent_model, control.
std::vector<KeyRow> common_rows() {
  std::vector<KeyRow> rows{
      key(Section::common, {"task"}, "`homing` \\| `formation`", "required", "which experiment", true, "",
          ""),
      key(Section::common, {"name", "description"}, "text", "none", "free text, ignored", false,
          "my scenario", ""),
      key(Section::common, {"seed"}, "integer from 0 to 2^64 - 1", "1",
          "base seed; every random draw derives from it", true, "1", ""),
      key(Section::common, {"simulation.integrator"}, "`euler` \\| `rk4`", "`euler`", "fixed-step integrator",
          true, "euler", ""),
      key(Section::common, {"simulation.dt"}, "number > 0", "0.01", "step", true, "0.01", ""),
      key(Section::common, {"simulation.duration"}, "number >= dt", "10",
          "final time: the run takes floor(duration/dt) whole steps (to within 1e-9), so it never passes "
          "`duration` (dt 0.03, duration 1 ends at t = 0.99)",
          true, "10", ""),
      key(Section::common, {"simulation.converged_below"}, "number >= 0", "1e-9",
          "stop an agent when its error value (V or W) drops below", false, "1.0e-9", ""),
      key(Section::common, {"simulation.diverged_above"}, "number > 0", "1e6",
          "stop when the state leaves it or is not finite (homing: an agent's norm; formation: any "
          "coordinate's "
          "magnitude)",
          false, "1.0e6", ""),
      key(Section::common, {"simulation.record_every"}, "integer >= 1", "1",
          "write every k-th step to trajectory/metrics (the final state always); `run` prints an estimate "
          "first when the CSVs would pass 1 GB",
          false, "1", ""),
      key(Section::common, {"simulation.max_steps"}, "integer >= 1", "1e8", "sanity limit on duration/dt",
          false, "100000000", ""),
      key(Section::common, {"noise.model"}, "`none` \\| `uniform` \\| `gaussian`", "`none`",
          "range error: d + U[-eps, eps] or d + N(0, sigma^2); `noise:` or `noise: {}` is `none`", true,
          "none", ""),
      key(Section::common, {"noise.magnitude"}, "number >= 0",
          "required unless `none`; refused with `none` (or no model)", "eps or sigma", false, "0.1", ""),
      key(Section::common, {"noise.dropout"}, "probability in [0, 1)", "0",
          "each range is missing at a sample with this probability; the estimate uses the ranges that "
          "arrived, with fewer than n + 1 the agent holds its last command (gradient: the edge's term is "
          "left out)",
          false, "0.1", ""),
      key(Section::common, {"noise.outliers"},
          "`{probability: p, magnitude: [lo, hi]}`, p in [0, 1], 0 <= lo <= hi", "none",
          "NLOS: a range reads d + noise + U[lo, hi] with probability p", false,
          "{probability: 0.05, magnitude: [0.5, 3.0]}", ""),
  };
  for (KeyRow& row : body_rows()) rows.push_back(std::move(row));
  for (KeyRow& row : std::vector<KeyRow>{
           key(Section::common, {"control.period"}, "number > 0, a whole multiple of `simulation.dt`",
               "every step",
               "sampled-data control: the ranges are sampled and the command computed every `period` "
               "seconds, "
               "then held "
               "(zero-order hold); `check` prints the largest stable period and delay",
               false, "0.05", ""),
           key(Section::common, {"control.delay"}, "integer >= 0 (periods; needs `period`)", "0",
               "whole periods between a measurement and the command it produces (0 is applied before the "
               "first)",
               false, "1", ""),
       })
    rows.push_back(std::move(row));
  return rows;
}

// Keys of `task: homing`: the anchors, their error, the controller, the agents.
std::vector<KeyRow> homing_rows() {
  return {
      key(Section::homing, {"anchors"}, "list of p points, each n numbers", "required",
          "ã: where the controller believes the anchors are; p >= n+1, not affinely dependent", true,
          "[[0, 0], [10, 0], [0, 10]]", "[[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 10]]"),
      key(Section::homing, {"anchor_error.rotation"}, "degrees (2-D) or `{axis: [x,y,z], angle: deg}` (3-D)",
          "none", "T of a = T ã + r", true, "30", "{axis: [0, 0, 1], angle: 30}"),
      key(Section::homing, {"anchor_error.matrix"}, "n x n list of rows", "none",
          "any invertible T instead of a rotation", false, "[[1, 0], [0, 1]]",
          "[[1, 0, 0], [0, 1, 0], [0, 0, 1]]"),
      key(Section::homing, {"anchor_error.translation"}, "n numbers", "zeros", "r", true, "[1, 2]",
          "[1, 2, 3]"),
      key(Section::homing, {"controller.gain"}, "number alpha (C = alpha I) or n x n matrix", "required", "C",
          true, "-5", ""),
      key(Section::homing, {"controller.pairs"},
          "`all` \\| `reference` \\| `{reference: k}` \\| `[[i, j], ...]`", "`all`", "the pair set I", false,
          "all", ""),
      key(Section::homing, {"agents"}, "list of `{start: [..], target: [..]}`", "required",
          "independent agents; `target` (x_eq, anchor frame) defaults to the origin; unicycles only: "
          "`heading` "
          "(degrees, default 0), the initial theta(0)",
          true, "[{start: [8, 6], target: [2, 3]}, {start: [-4, 5], target: [0, 0]}]",
          "[{start: [8, 6, 4], target: [2, 3, 1]}, {start: [-4, 5, 2], target: [0, 0, 0]}]"),
      // A key inside each agent: the template shows a whole `agents:` line that uses it.
      key(Section::homing, {"agents[].waypoints"}, "list of `{t: time, target: [..]}`, t from 0, increasing",
          "none",
          "an agent's time-varying target instead of `target`: the last entry with t_k <= t is in force (see "
          "Time-varying targets)",
          false,
          "[{start: [8, 6], waypoints: [{t: 0, target: [2, 3]}, {t: 5, target: [0, 0]}]}, {start: [-4, 5]}]",
          "[{start: [8, 6, 4], waypoints: [{t: 0, target: [2, 3, 1]}, {t: 5, target: [0, 0, 0]}]}, {start: "
          "[-4, 5, "
          "2]}]"),
  };
}

// Keys of `task: formation`: the shape, the start, the law.
std::vector<KeyRow> formation_rows() {
  return {
      key(Section::formation, {"formation"}, "list of m points, each n numbers", "required",
          "X_eq, one row per agent. Distance-coupled: m >= n+1, not affinely dependent (2-D: not collinear). "
          "Gradient: m >= max(2, n). At most 10000 agents (distance-coupled; its model is O(m n)), 2000 for "
          "the "
          "gradient law (it stores its graph)",
          true, "[[0, 0], [10, 0], [10, 10], [0, 10]]", "[[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 10]]"),
      key(Section::formation, {"formation_schedule"},
          "list of `{t: time, formation: [m points]}`, t from 0, increasing", "none",
          "time-varying target shapes instead of `formation` (not both): the last entry with t_k <= t is in "
          "force; "
          "every shape has the same m agents in n-D (see Time-varying targets)",
          false,
          "[{t: 0, formation: [[0, 0], [10, 0], [10, 10], [0, 10]]}, {t: 5, formation: [[0, 0], [12, 0], "
          "[12, 8], [0, 8]]}]",
          "[{t: 0, formation: [[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 10]]}, {t: 5, formation: [[0, 0, "
          "0], [12, 0, 0], "
          "[0, 8, 0], [0, 0, 8]]}]"),
      key(Section::formation, {"start.positions"}, "list of m points", "none",
          "explicit X(0); excludes the three keys below", false, "[[1, 2], [9, 1], [11, 9], [0, 12]]",
          "[[1, 0, 0], [9, 1, 0], [0, 11, 1], [1, 0, 9]]"),
      key(Section::formation, {"start.perturbation"}, "number >= 0", "0",
          "eps of X(0) = R (X_eq + omega) + r, omega_ik ~ U[-eps, eps]", true, "1", ""),
      key(Section::formation, {"start.rotation"}, "degrees (2-D) or `{axis: [x,y,z], angle: deg}` (3-D)", "0",
          "R, about the origin", true, "30", "{axis: [0, 0, 1], angle: 30}"),
      key(Section::formation, {"start.translation"}, "n numbers", "zeros", "r", true, "[5, 5]", "[5, 5, 5]"),
      key(Section::formation, {"start.heading"}, "degrees, or a list of m", "0",
          "unicycle only: theta_k(0), one for all agents or one each (with `positions` too)", false, "0", ""),
  };
}

// Every row, in the document's order: common, homing, formation.
const std::vector<KeyRow>& key_rows() {
  static const std::vector<KeyRow> rows = [] {
    std::vector<KeyRow> all = common_rows();
    for (auto* section : {&homing_rows, &formation_rows, &law_rows})
      for (KeyRow& row : section()) all.push_back(std::move(row));
    all.push_back(key(Section::formation, {"noise"}, "as above", "`none`",
                      "range error, one draw per measurement", false, "", "", true));
    return all;
  }();
  return rows;
}

std::string markdown_table(Section section) {
  std::string out = "| key | type | default | meaning |\n|---|---|---|---|\n";
  for (const KeyRow& row : key_rows()) {
    if (row.section != section) continue;
    std::string keys;
    for (const auto& p : row.paths) keys += (keys.empty() ? "`" : ", `") + p + "`";
    out += "| " + keys + " | " + row.type + " | " + row.default_value + " | " + row.meaning + " |\n";
  }
  return out;
}

// Markdown cell -> comment text: no code quotes, no table escapes.
std::string plain(const std::string& markdown) {
  std::string out;
  for (std::size_t i = 0; i < markdown.size(); ++i) {
    if (markdown[i] == '`') continue;
    if (markdown[i] == '\\' && i + 1 < markdown.size() && markdown[i + 1] == '|') continue;
    out += markdown[i];
  }
  return out;
}

struct TemplateSpec {
  std::string task;
  int dimension = 2;
  std::string law;  ///< a name of law_names()
};

struct Entry {
  std::string path;
  const KeyRow* row;
};

std::string entry_line(const std::string& indent, const std::string& key, const Entry& e,
                       const TemplateSpec& spec) {
  const KeyRow& row = *e.row;
  std::string value = spec.dimension == 3 && !row.value3.empty() ? row.value3 : row.value2;
  if (const std::string* law_value = row.value_for(spec.law)) value = *law_value;
  if (e.path == "task") value = spec.task;
  std::string line = (row.set ? indent : indent + "# ") + key + ": " + value;
  line.resize(std::max<std::size_t>(line.size() + 2, 44), ' ');
  const std::string default_text = plain(row.default_value);
  const bool required = default_text.rfind("required", 0) == 0;
  // A key inside list items (agents[].waypoints) is shown on its list's line: name it.
  const std::string named = e.path.find("[].") != std::string::npos ? e.path + ": " : "";
  return line + "# " + plain(row.type) + "; " + (required ? "" : "default ") + default_text + ". " + named +
         plain(row.meaning) + "\n";
}

std::string scenario_template(const TemplateSpec& spec) {
  const Section task = spec.task == "homing" ? Section::homing : Section::formation;
  // Order: the common top-level keys, the task's keys, then simulation and noise.
  std::vector<Entry> entries;
  const auto is_tail = [](const std::string& p) {
    return p.rfind("simulation.", 0) == 0 || p.rfind("noise.", 0) == 0;
  };
  for (int pass = 0; pass < 3; ++pass)
    for (const KeyRow& row : key_rows()) {
      if (row.doc_only || (row.section == Section::formation && !row.applies_to(spec.law))) continue;
      const bool wanted = pass == 1
                              ? row.section == task
                              : row.section == Section::common && is_tail(row.paths.front()) == (pass == 2);
      if (!wanted) continue;
      for (const auto& p : row.paths) entries.push_back({p, &row});
    }

  std::string name = "dcoupling new " + spec.task + " --dimension " + std::to_string(spec.dimension);
  if (spec.task == "formation") name += " --law " + spec.law;
  std::string out =
      "# A " + spec.task + " scenario in " + std::to_string(spec.dimension) + "-D, written by `" + name +
      "`.\n"
      "# It runs as it is: dcoupling check FILE; dcoupling run FILE.\n"
      "# Every key is listed: the ones set are in use, the commented ones show their default or an\n"
      "# example. Each comment says: type; default. meaning (the tables of docs/scenarios.md).\n";
  for (std::size_t i = 0; i < entries.size();) {
    const std::string& path = entries[i].path;
    const std::size_t dot = path.find('.');
    if (const std::size_t items = path.find("[]."); items != std::string::npos) {
      out += entry_line("", path.substr(0, items), entries[i], spec);  // `# agents: [{..., waypoints: ...}]`
      ++i;
      continue;
    }
    if (dot == std::string::npos) {
      out += entry_line("", path, entries[i], spec);
      ++i;
      continue;
    }
    const std::string parent = path.substr(0, dot);
    std::size_t end = i;
    bool any_set = false;
    while (end < entries.size() && entries[end].path.rfind(parent + ".", 0) == 0)
      any_set |= entries[end++].row->set;
    out += (any_set ? "" : "# ") + parent + ":\n";
    for (; i < end; ++i) out += entry_line("  ", entries[i].path.substr(dot + 1), entries[i], spec);
  }
  return out;
}

struct NewArgs {
  std::string task, law, out, keys;
  int dimension = 2;
  bool force = false;
};

int run_new(const NewArgs& args) {
  if (!args.keys.empty()) {
    const Section section = args.keys == "common"   ? Section::common
                            : args.keys == "homing" ? Section::homing
                                                    : Section::formation;
    std::cout << markdown_table(section);
    return kOk;
  }
  if (args.task.empty()) {
    std::cerr << "error: new: expected the task, homing or formation (or --keys SECTION)\n";
    return kBadInput;
  }
  if (args.task == "homing" && !args.law.empty()) {
    std::cerr << "error: --law: applies to formations only (homing has one law)\n";
    return kBadInput;
  }
  TemplateSpec spec{args.task, args.dimension,
                    args.law.empty() ? std::string(law_names().front()) : args.law};
  const std::string text = scenario_template(spec);
  if (args.out.empty() || args.out == "-") {
    std::cout << text;
    return kOk;
  }
  // Only a regular file is the user's to lose (a device or FIFO is written through; a folder refused).
  if (std::filesystem::is_regular_file(args.out) && !args.force) {
    std::cerr << "error: " << args.out << ": the file exists; --force replaces it\n";
    return kBadInput;
  }
  io::write_file_atomically(args.out, text);
  std::cout << "wrote " << args.out << "; next: dcoupling check " << args.out << " && dcoupling run "
            << args.out << "\n";
  return kOk;
}

}  // namespace

void register_new(CLI::App* cmd, Action& action) {
  auto args = std::make_shared<NewArgs>();
  cmd->add_option("task", args->task, "homing or formation")->check(CLI::IsMember({"homing", "formation"}));
  cmd->add_option("--dimension", args->dimension, "2 or 3 (default 2)")->check(CLI::IsMember({2, 3}));
  const std::vector<std::string> laws = formation_law_names();
  std::vector<std::string> described = laws;
  described.front() += " (default)";
  cmd->add_option("--law", args->law, "Formation law: " + joined(described, ", ", " or "))
      ->check(CLI::IsMember(laws));
  cmd->add_option("--out", args->out, "File to write (default: standard output)");
  cmd->add_flag("--force", args->force, "Replace an existing --out file");
  cmd->add_option("--keys", args->keys, "Print the key table of one section of docs/scenarios.md instead")
      ->check(CLI::IsMember({"common", "homing", "formation"}));
  cmd->callback([&action, args] { action = [args] { return run_new(*args); }; });
}

}  // namespace dcoupling::cli
