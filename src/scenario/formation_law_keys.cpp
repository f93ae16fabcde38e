#include "formation_law_keys.hpp"

#include <sstream>
#include <string>
#include <utility>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/homing_output.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "scenario_fields.hpp"

namespace dcoupling::scenario {
namespace {

// The gradient law stores its graph (the complete graph has m(m-1)/2 edges): beyond this its
// set-up alone is slow.
constexpr std::int64_t kMaxGradientAgents = 2'000;

std::vector<std::pair<int, int>> parse_edges(const YamlValue& value, int m) {
  if (value.is_scalar()) {
    value.as_choice({"complete"});
    return {};
  }
  std::vector<std::pair<int, int>> edges;
  for (const auto& item : value.items()) {
    if (!item.is_sequence() || item.node().size() != 2) item.fail("an edge [i, j] of agent indices");
    const auto ij = item.items();
    for (const auto& end : ij) {
      const std::int64_t k = end.as_integer();
      if (k < 0 || k >= m)
        throw io::InputError(end.location(), end.key_path(),
                             "an agent index in [0, " + value_text(m - 1) + "]", value_text(k));
    }
    edges.emplace_back(static_cast<int>(ij[0].as_integer()), static_cast<int>(ij[1].as_integer()));
  }
  if (edges.empty()) value.fail("'complete' or a non-empty list of edges [i, j]");
  return edges;
}

// ---- distance-coupled: gain C (alpha or n x n), pairs I ----

void parse_keys(DistanceCoupledParameters& p, const YamlValue& controller, const YamlValue&, int n, int m) {
  if (const auto edges = controller.find("edges"))
    edges->fail_message("'edges' belongs to law: gradient; the distance-coupled law takes 'pairs'");
  p.gain = parse_gain(controller.at("gain"), n);
  p.pairs = PairSet::all_pairs();
  if (const auto pairs = controller.find("pairs")) p.pairs = parse_pairs(*pairs, m, "agent");
}

void write_summary(const DistanceCoupledFormation& law, nlohmann::json& out) {
  out["gain"] = matrix_rows(law.gain());
  out["pairs"] = law.estimator().pair_set().describe();
  out["pair_count"] = law.estimator().pair_count();
  out["condition_number"] = law.estimator().gram_condition_number();
}

void write_check(const DistanceCoupledFormation& law, std::ostream& os) {
  const auto& est = law.estimator();
  os << "  pairs " << est.pair_set().describe() << " (" << est.pair_count()
     << "), cond(A^T A) = " << est.gram_condition_number() << "\n  gain C =";
  const Eigen::MatrixXd& C = law.gain();
  if (C.isApprox(C(0, 0) * Eigen::MatrixXd::Identity(C.rows(), C.cols()), 0.0)) {
    os << " " << C(0, 0) << " I";
  } else {
    for (Eigen::Index r = 0; r < C.rows(); ++r) {
      os << " [";
      for (Eigen::Index c = 0; c < C.cols(); ++c) os << (c ? ", " : "") << C(r, c) + 0.0;
      os << "]";
    }
  }
  os << "\n";
}

std::vector<KeyDoc> key_docs(const DistanceCoupledParameters&) {
  return {{"controller.gain", "number alpha (C = alpha I) or n x n matrix", "required",
           "C (stable for alpha < 0, the paper uses -5)", true, "-5"},
          {"controller.pairs", "`all` \\| `reference` \\| `{reference: k}` \\| `[[i, j], ...]`", "`all`",
           "the pair set I over the agents", false, "all"}};
}

void write_parameters(const DistanceCoupledParameters& p, nlohmann::json& out) {
  out["gain"] = matrix_rows(p.gain);
  out["pairs"] = pair_set_json(p.pairs);
}

// ---- gradient: gain k > 0, edges E ----

void parse_keys(GradientParameters& p, const YamlValue& controller, const YamlValue& formation, int, int m) {
  if (m > kMaxGradientAgents)
    formation.fail("at most " + value_text(kMaxGradientAgents) + " agents for law: gradient");
  const YamlValue gain = controller.at("gain");
  if (const auto pairs = controller.find("pairs"))
    pairs->fail_message("'pairs' belongs to law: distance-coupled; the gradient law takes 'edges'");
  if (!gain.is_scalar()) gain.fail("a number k > 0 (the gradient law takes a scalar gain)");
  p.gain = gain.as_number();
  if (!(p.gain > 0.0))
    throw io::InputError(
        gain.location(), gain.key_path(),
        "k > 0 for law: gradient (u_i = -k sum (|x_i - x_j|^2 - d*_ij^2)(x_i - x_j); unlike the "
        "distance-coupled alpha, a negative k climbs away from the formation)",
        io::format_number(p.gain));
  if (const auto edges = controller.find("edges")) p.edges = parse_edges(*edges, m);
}

void write_summary(const GradientFormation& law, nlohmann::json& out) {
  out["gain"] = law.gain();
  out["edges"] = law.is_complete_graph() ? nlohmann::json("complete") : nlohmann::json::array();
  if (!law.is_complete_graph())
    for (const auto& [i, j] : law.edges()) out["edges"].push_back({i, j});
  out["edge_count"] = law.edges().size();
  if (const auto rigidity = framework_rigidity(law)) {
    out["rigidity_rank"] = rigidity->rank;
    out["rigid_rank"] = rigidity->rigid_rank;
  }
}

void write_check(const GradientFormation& law, std::ostream& os) {
  os << "  gain k = " << law.gain() << ", edges "
     << (law.is_complete_graph() ? std::string("complete") : std::string("listed")) << " ("
     << law.edges().size() << ")";
  if (const auto rigidity = framework_rigidity(law)) {
    os << ", rigidity rank " << rigidity->rank << " of " << rigidity->rigid_rank << " needed: "
       << (rigidity->rigid() ? "infinitesimally rigid" : "FLEXIBLE (the edges do not fix the shape)");
  }
  os << "\n";
}

std::vector<KeyDoc> key_docs(const GradientParameters&) {
  return {{"controller.gain", "number k", "required", "k (must be > 0)", true, "0.01"},
          {"controller.edges", "`complete` \\| `[[i, j], ...]`", "`complete`",
           "the undirected graph; d*_ij = \\|x_eq,i - x_eq,j\\|", false, "complete"}};
}

void write_parameters(const GradientParameters& p, nlohmann::json& out) {
  out["gain"] = p.gain;
  out["edges"] = p.edges.empty() ? nlohmann::json("complete") : nlohmann::json::array();
  for (const auto& [i, j] : p.edges) out["edges"].push_back({i, j});
}

}  // namespace

nlohmann::json matrix_rows(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    rows.push_back(to_json((m.row(r).array() + 0.0).matrix().transpose()));
  return rows;
}

FormationLawParameters parse_law_keys(const YamlValue& controller, const YamlValue& formation, int n, int m) {
  FormationLawParameters law;  // the first alternative: distance-coupled
  if (const auto value = controller.find("law")) {
    law = alternative_named<FormationLawParameters>(value->as_choice(law_names()));
  }
  std::visit([&](auto& p) { parse_keys(p, controller, formation, n, m); }, law);
  return law;
}

std::vector<OwnedKeyDocs> formation_law_key_docs() {
  std::vector<OwnedKeyDocs> docs;
  [&docs]<std::size_t... I>(std::index_sequence<I...>) {
    (docs.push_back({std::variant_alternative_t<I, FormationLawParameters>::name,
                     key_docs(std::variant_alternative_t<I, FormationLawParameters>{})}),
     ...);
  }
  (std::make_index_sequence<std::variant_size_v<FormationLawParameters>>{});
  return docs;
}

nlohmann::json pair_set_json(const PairSet& pairs) {
  switch (pairs.kind) {
    case PairSet::Kind::all: return "all";
    case PairSet::Kind::reference:
      if (pairs.reference_anchor == 0) return "reference";
      return {{"reference", pairs.reference_anchor}};
    case PairSet::Kind::explicit_list: {
      nlohmann::json list = nlohmann::json::array();
      for (const auto& [i, j] : pairs.pairs) list.push_back({i, j});
      return list;
    }
  }
  return nullptr;
}

nlohmann::json law_parameters_json(const FormationLawParameters& law) {
  nlohmann::json out = {{"law", std::string(law_name(law))}};
  std::visit([&out](const auto& p) { write_parameters(p, out); }, law);
  return out;
}

void write_law_summary(const FormationLawVariant& law, nlohmann::json& out) {
  std::visit([&out](const auto& l) { write_summary(l, out); }, law);
}

std::string law_check_text(const FormationLawVariant& law) {
  std::ostringstream os;
  os.precision(6);
  std::visit([&os](const auto& l) { write_check(l, os); }, law);
  return os.str();
}

}  // namespace dcoupling::scenario
