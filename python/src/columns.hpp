#pragma once
// Numpy columns as the localization pipeline's typed inputs (io::RangeTable, io::AnchorTable): shared by
// locate/calibrate and survey. A column that cannot be one is an InvalidInput naming it.
#include <map>
#include <span>
#include <string>
#include <vector>

#include "common.hpp"
#include "dcoupling/io/range_table.hpp"

namespace dcoupling::python {

using IntArray = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>;

/// `values` as a 1-D array, and as float64 (no copy when it is one): InvalidInput naming `name` otherwise.
py::array column_array(py::handle values, const std::string& name);
DoubleArray number_column(py::handle values, const std::string& name);

/// Ids as a file's field holds them: integers in decimal, floats in shortest round-trip form
/// (NaN: empty), anything else as str(); each distinct value converted once.
io::IdColumn id_column(py::handle values, const std::string& name);

/// The ranges' columns (t, epoch, anchor_id | anchor_a, anchor_b, tag_id, range | tdoa, gt_x,
/// gt_y, gt_z) as a RangeTable viewing the arrays, which `keep` holds (destroy with the GIL).
struct RangeColumnsIn {
  io::RangeTable table;
  std::vector<py::object> keep;

  RangeColumnsIn(const py::dict& columns, bool tdoa);
};

/// A side table's columns (bias, weights, rigid body), each required: ids and numbers by name.
struct SideTableIn {
  std::map<std::string, io::IdColumn> ids;
  std::map<std::string, DoubleArray> numbers;
  SideTableIn(const py::dict& columns, const std::string& name, const std::vector<std::string>& id_names,
              const std::vector<std::string>& number_names);
  std::span<const double> number(const std::string& key) const {
    const DoubleArray& a = numbers.at(key);
    return {a.data(), static_cast<std::size_t>(a.size())};
  }
};

/// Anchors from columns anchor_id, x, y[, z] named `name` (the package makes them for a (p, n) array).
io::AnchorTable anchors_from(const py::dict& columns, const std::string& name = "anchors");

}  // namespace dcoupling::python
