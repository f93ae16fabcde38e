#include "columns.hpp"

#include <bit>
#include <cmath>
#include <string_view>
#include <unordered_map>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::python {

py::array column_array(py::handle values, const std::string& name) {
  py::array column;
  try {
    column = py::array::ensure(values);
  } catch (const py::error_already_set&) {
  }
  if (!column) {
    PyErr_Clear();
    throw InvalidInput(name, "a column (a 1-D array)",
                       std::string(py::str(py::type::of(values).attr("__name__"))));
  }
  if (column.ndim() != 1) throw InvalidInput(name, "a 1-D column", "shape " + shape_text(column));
  return column;
}

std::string dtype_text(const py::array& column) { return "dtype " + std::string(py::str(column.dtype())); }

// A column of numbers, viewed without a copy when it is float64 already.
DoubleArray number_column(py::handle values, const std::string& name) {
  const py::array column = column_array(values, name);
  if (std::string_view("iubf").find(column.dtype().kind()) == std::string_view::npos)
    throw InvalidInput(name, "numbers", dtype_text(column));
  return DoubleArray::ensure(column);
}

// Ids as a file's field holds them: integers in decimal, floats in shortest round-trip form (NaN:
// empty), anything else as str(); each distinct value converted once.
io::IdColumn id_column(py::handle values, const std::string& name) {
  const py::array column = column_array(values, name);
  io::IdColumn out;
  const auto n = static_cast<std::size_t>(column.size());
  out.codes.resize(n);
  const char kind = column.dtype().kind();
  const auto code = [&out](auto& seen, auto key, auto&& text) {
    const auto [it, fresh] = seen.try_emplace(key, static_cast<std::int32_t>(out.ids.size()));
    if (fresh) out.ids.push_back(text());
    return it->second;
  };
  if (kind == 'i' || kind == 'u' || kind == 'b') {
    const IntArray ints = IntArray::ensure(column);
    std::unordered_map<std::int64_t, std::int32_t> seen;
    for (std::size_t i = 0; i < n; ++i) {
      const std::int64_t v = ints.data()[i];
      out.codes[i] = code(seen, v, [v] { return std::to_string(v); });
    }
  } else if (kind == 'f') {
    const DoubleArray reals = DoubleArray::ensure(column);
    std::unordered_map<std::uint64_t, std::int32_t> seen;
    for (std::size_t i = 0; i < n; ++i) {
      const double v = reals.data()[i];
      out.codes[i] = code(seen, std::bit_cast<std::uint64_t>(v), [v] {
        std::string text;
        if (!std::isnan(v)) io::append_number(text, v);
        return text;
      });
    }
  } else {
    std::unordered_map<std::string, std::int32_t> seen;
    std::size_t i = 0;
    for (const py::handle item : column) {
      std::string text = py::str(item);
      out.codes[i++] = code(seen, text, [&text] { return text; });
    }
  }
  return out;
}

// The ranges' columns as a RangeTable viewing the arrays, which `keep` holds.
RangeColumnsIn::RangeColumnsIn(const py::dict& columns, bool tdoa) {
  table.tdoa = tdoa;
  const auto has = [&](const char* key) { return columns.contains(key); };
  for (const char* key :
       {"t", tdoa ? "anchor_a" : "anchor_id", tdoa ? "anchor_b" : "t", tdoa ? "tdoa" : "range"})
    if (!has(key))
      throw InvalidInput("ranges",
                         std::string("the columns ") +
                             (tdoa ? "t, anchor_a, anchor_b, tdoa" : "t, anchor_id, range") +
                             " (and optional epoch, tag_id, gt_x, gt_y, gt_z)",
                         "no '" + std::string(key) + "'");
  const auto numbers = [&](const char* key, std::span<const double>& into) {
    if (!has(key)) return;
    DoubleArray a = number_column(columns[key], "ranges['" + std::string(key) + "']");
    into = {a.data(), static_cast<std::size_t>(a.size())};
    keep.push_back(std::move(a));
  };
  numbers("t", table.t);
  numbers(tdoa ? "tdoa" : "range", table.range);
  numbers("gt_x", table.gt_x);
  numbers("gt_y", table.gt_y);
  numbers("gt_z", table.gt_z);
  if (has("epoch")) {
    const py::array column = column_array(columns["epoch"], "ranges['epoch']");
    const char kind = column.dtype().kind();
    if (kind == 'f') {
      numbers("epoch", table.epoch_real);
    } else if (kind == 'i' || kind == 'u' || kind == 'b') {
      IntArray a = IntArray::ensure(column);
      table.epoch = {a.data(), static_cast<std::size_t>(a.size())};
      keep.push_back(std::move(a));
    } else {
      throw InvalidInput("ranges['epoch']", "integers", dtype_text(column));
    }
  }
  const char* const anchor = tdoa ? "anchor_a" : "anchor_id";
  if (has(anchor)) table.anchor = id_column(columns[anchor], "ranges['" + std::string(anchor) + "']");
  if (tdoa && has("anchor_b")) table.anchor_b = id_column(columns["anchor_b"], "ranges['anchor_b']");
  if (has("tag_id")) table.tag = id_column(columns["tag_id"], "ranges['tag_id']");
}

// Anchors from columns anchor_id, x, y[, z] (the package makes them for a (p, n) array).
io::AnchorTable anchors_from(const py::dict& columns, const std::string& name) {
  for (const char* key : {"anchor_id", "x", "y"})
    if (!columns.contains(key))
      throw InvalidInput(name, "the columns anchor_id, x, y[, z]", "no '" + std::string(key) + "'");
  const io::IdColumn ids = id_column(columns["anchor_id"], name + "['anchor_id']");
  std::vector<std::string> row_ids;
  for (const std::int32_t c : ids.codes) row_ids.push_back(ids.ids[static_cast<std::size_t>(c)]);
  const int dimension = columns.contains("z") ? 3 : 2;
  Eigen::MatrixXd points(dimension, static_cast<Eigen::Index>(row_ids.size()));
  static const char* const axes[3] = {"x", "y", "z"};
  for (int k = 0; k < dimension; ++k) {
    const DoubleArray a = number_column(columns[axes[k]], name + "['" + std::string(axes[k]) + "']");
    if (static_cast<std::size_t>(a.size()) != row_ids.size())
      throw InvalidInput(name + "['" + std::string(axes[k]) + "']",
                         "as many entries as 'anchor_id' (" + std::to_string(row_ids.size()) + ")",
                         std::to_string(a.size()));
    for (std::size_t j = 0; j < row_ids.size(); ++j) points(k, static_cast<Eigen::Index>(j)) = a.data()[j];
  }
  return io::anchor_table(name, row_ids, points);
}

SideTableIn::SideTableIn(const py::dict& columns, const std::string& name,
                         const std::vector<std::string>& id_names,
                         const std::vector<std::string>& number_names) {
  std::string all;
  for (const auto* names : {&id_names, &number_names})
    for (const std::string& key : *names) all += (all.empty() ? "" : ", ") + key;
  for (const auto* names : {&id_names, &number_names})
    for (const std::string& key : *names)
      if (!columns.contains(key)) throw InvalidInput(name, "the columns " + all, "no '" + key + "'");
  for (const std::string& key : id_names)
    ids.emplace(key, id_column(columns[key.c_str()], name + "['" + key + "']"));
  for (const std::string& key : number_names)
    numbers.emplace(key, number_column(columns[key.c_str()], name + "['" + key + "']"));
}

}  // namespace dcoupling::python
