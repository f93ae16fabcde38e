#include "dcoupling/io/roa_output.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::io {

std::string roa_csv(const std::vector<const std::vector<SweepCell>*>& series,
                    const std::vector<RoaColumn>& columns) {
  const std::size_t rows = series.empty() ? 0 : series.front()->size();
  for (const auto* cells : series)
    if (cells->size() != rows)
      throw InvalidInput("roa.csv", "series of " + value_text(rows) + " cells", value_text(cells->size()));
  std::string csv;
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (columns[c].series >= series.size())
      throw InvalidInput("roa.csv columns", {c}, "a series below " + value_text(series.size()),
                         value_text(columns[c].series) + " (column " + columns[c].name + ")");
    csv += c ? "," : "";
    csv += columns[c].name;
  }
  csv += '\n';
  using Field = RoaColumn::Field;
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      const SweepCell& cell = (*series[columns[c].series])[r];
      if (c) csv += ',';
      switch (columns[c].field) {
        case Field::rotation_deg: append_number(csv, cell.point.rotation_deg); break;
        case Field::perturbation: append_number(csv, cell.point.perturbation); break;
        case Field::trials: csv += value_text(cell.trials); break;
        case Field::converged: csv += value_text(cell.converged); break;
        case Field::diverged: csv += value_text(cell.diverged); break;
        case Field::undecided: csv += value_text(cell.undecided); break;
        case Field::diverged_fraction: append_number(csv, cell.diverged_fraction()); break;
        case Field::predicted_stable: csv += cell.predicted_stable ? '1' : '0'; break;
        case Field::prediction: csv += to_string(cell.prediction); break;
        case Field::deadlock_trials: csv += value_text(cell.deadlock_trials); break;
        case Field::deadlock_rate: append_number(csv, cell.deadlock_rate()); break;
        case Field::collision_trials: csv += value_text(cell.collision_trials); break;
        case Field::collision_rate: append_number(csv, cell.collision_rate()); break;
        case Field::key_value:
          if (columns[c].key >= cell.point.key_value.size())
            throw InvalidInput("roa.csv columns", {c},
                               "a key below " + value_text(cell.point.key_value.size()),
                               value_text(columns[c].key) + " (column " + columns[c].name + ")");
          append_number(csv, cell.point.key_value[columns[c].key]);
          break;
      }
    }
    csv += '\n';
  }
  return csv;
}

namespace {
void append_count_columns(std::vector<RoaColumn>& columns, const std::vector<SweepCell>& cells) {
  using Field = RoaColumn::Field;
  for (const auto& [name, field] : {std::pair{"trials", Field::trials},
                                    {"converged", Field::converged},
                                    {"diverged", Field::diverged},
                                    {"undecided", Field::undecided},
                                    {"diverged_fraction", Field::diverged_fraction},
                                    {"predicted_stable", Field::predicted_stable},
                                    {"prediction", Field::prediction}})
    columns.push_back({name, field});
  // A safety scenario's trials: the deadlock and collision counts per point (docs/scenarios.md).
  bool safety = false;
  for (const SweepCell& cell : cells) safety = safety || cell.safety_trials > 0;
  if (!safety) return;
  for (const auto& [name, field] : {std::pair{"deadlock_trials", Field::deadlock_trials},
                                    {"deadlock_rate", Field::deadlock_rate},
                                    {"collision_trials", Field::collision_trials},
                                    {"collision_rate", Field::collision_rate}})
    columns.push_back({name, field});
}
}  // namespace

std::string roa_csv(const std::vector<SweepCell>& cells, bool rotations, bool perturbations) {
  using Field = RoaColumn::Field;
  std::vector<RoaColumn> columns;
  if (rotations) columns.push_back({"rotation_deg", Field::rotation_deg});
  if (perturbations) columns.push_back({"perturbation", Field::perturbation});
  append_count_columns(columns, cells);
  return roa_csv({&cells}, columns);
}

std::string roa_csv(const std::vector<SweepCell>& cells, const SweepSpec& spec) {
  using Field = RoaColumn::Field;
  std::vector<RoaColumn> columns;
  for (const SweepAxis& axis : sweep_axes(spec)) switch (axis.kind) {
      case SweepAxis::Kind::rotation: columns.push_back({"rotation_deg", Field::rotation_deg}); break;
      case SweepAxis::Kind::perturbation: columns.push_back({"perturbation", Field::perturbation}); break;
      case SweepAxis::Kind::key:
        columns.push_back({spec.keys[axis.key].key, Field::key_value, 0, axis.key});
        break;
    }
  append_count_columns(columns, cells);
  return roa_csv({&cells}, columns);
}

}  // namespace dcoupling::io
