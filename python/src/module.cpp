// dcoupling._core: the library's estimator, scenarios, simulators, sweeps and localization
// for numpy users. The package's __init__.py re-exports it and documents the conventions.
#include "common.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/input_error.hpp"
#include "dcoupling/version.hpp"

namespace dcoupling::python {
namespace {

// The InputError type, created once with the module and kept for the translator.
PyObject* input_error_type = nullptr;

}  // namespace
}  // namespace dcoupling::python

PYBIND11_MODULE(_core, m) {
  using namespace dcoupling::python;
  m.doc() = "Compiled core of the dcoupling package (use `import dcoupling`).";
  m.attr("__version__") = dcoupling::version_string;  // project(VERSION), the one source

  // A ValueError that says where in the scenario the problem is (the CLI's message).
  input_error_type = PyErr_NewExceptionWithDoc(
      "dcoupling.InputError",
      "Bad scenario input: a ValueError with .file, .line, .column (1-based, 0 when unknown), .key and the "
      "message the command line prints (FILE:LINE:COL: key: expected ..., got ...).",
      PyExc_ValueError, nullptr);
  if (!input_error_type) throw py::error_already_set();
  m.add_object("InputError", py::handle(input_error_type));
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const dcoupling::io::InputError& e) {
      py::object value = py::reinterpret_borrow<py::object>(input_error_type)(e.what());
      value.attr("file") = e.where().file;
      value.attr("line") = e.where().line;
      value.attr("column") = e.where().column;
      value.attr("key") = e.key();
      value.attr("message") = e.message();  // without the location and key
      PyErr_SetObject(input_error_type, value.ptr());
    } catch (const dcoupling::InvalidInput& e) {
      // A ValueError as before, with the parts a caller points at the value by: the field
      // ("ranges['range']", "smooth_lag"), the entries at fault (rows), what was expected and what came.
      py::object value = py::reinterpret_borrow<py::object>(PyExc_ValueError)(e.what());
      value.attr("field") = e.field();
      py::list entries;
      for (const std::size_t k : e.entries()) entries.append(k);
      value.attr("entries") = entries;
      value.attr("expected") = e.expected();
      value.attr("got") = e.got();
      PyErr_SetObject(PyExc_ValueError, value.ptr());
    } catch (const Cancelled&) {
      PyErr_SetString(PyExc_KeyboardInterrupt, "cancelled");
    }
  });

  init_estimation(m);
  init_scenario(m);
  init_simulate(m);
  init_sweep(m);
  init_localization(m);
  init_survey(m);
  init_bench(m);
  init_live(m);
}
