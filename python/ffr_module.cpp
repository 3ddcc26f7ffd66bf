// _ffr: the pipeline's stages for Python (docs/python.md). Each function takes file paths, runs
// the same library code as the command of the same name and returns the artifact as JSON text;
// the package python/ffr/__init__.py turns dicts into files and the JSON into dicts with numpy
// arrays. InputError and NumericalError become ffr.InputError (a ValueError) and
// ffr.NumericalError (a RuntimeError) with the same one-line message.
#include <pybind11/pybind11.h>

#include <string>

#include "closedloop/simulate.hpp"
#include "io/errors.hpp"
#include "io/json_reader.hpp"
#include "model/grid.hpp"
#include "model/model_builder.hpp"
#include "model/model_io.hpp"
#include "mpc/controller_design.hpp"
#include "primary/primary_artifact.hpp"
#include "primary/primary_design.hpp"
#include "primary/primary_io.hpp"
#include "reduce/reduced_artifact.hpp"
#include "reduce/reduction.hpp"
#include "reduce/reduction_io.hpp"

namespace py = pybind11;

namespace {

// The artifacts as ffr writes them (one-space indentation: the same text as the files).
std::string dump(const nlohmann::json& j) { return j.dump(1); }

std::string py_build_model(const std::string& grid) {
  const ffr::model::Grid g = ffr::model::load_grid(grid);
  return dump(ffr::model::model_to_json(ffr::model::build_model(g)));
}

std::string py_reduce_model(const std::string& grid, const std::string& settings, int order) {
  ffr::reduce::ReductionOptions options;
  if (!settings.empty()) ffr::reduce::load_reduction_settings(settings, options);
  if (order > 0) {
    options.rule = ffr::reduce::OrderRule::kFixed;
    options.order = order;
  }
  const ffr::model::Grid g = ffr::model::load_grid(grid);
  return dump(ffr::reduce::to_json(ffr::reduce::to_artifact(ffr::reduce::reduce_model(g, options))));
}

std::string py_design_primary(const std::string& grid, const std::string& settings, int starts,
                              long long seed) {
  ffr::primary::DesignSettings s;
  if (!settings.empty()) ffr::primary::load_design_settings(settings, s);
  if (starts > 0) s.starts = starts;
  if (seed >= 0) s.seed = static_cast<std::uint64_t>(seed);
  const ffr::model::Grid g = ffr::model::load_grid(grid);
  return dump(ffr::primary::to_json(ffr::primary::to_artifact(ffr::primary::design_primary(g, s, {}))));
}

std::string py_design_controller(const std::string& reduced_path, const std::string& primary_path,
                                 const std::string& mpc_path, bool reference_solve) {
  const ffr::reduce::ReducedArtifact reduced = ffr::reduce::read_reduced(reduced_path, {});
  const ffr::primary::PrimaryArtifact primary = ffr::primary::read_primary(primary_path, {});
  ffr::mpc::check_same_grid(reduced, primary);
  const ffr::mpc::MpcConfig config = ffr::mpc::load_mpc_config(mpc_path, reduced.region_names);
  const ffr::mpc::ControllerDesign design =
      ffr::mpc::design_controller(reduced, primary, config, reference_solve);
  return dump(ffr::mpc::to_json(design.controller));
}

std::string py_simulate(const std::string& scenario, const std::string& output_dir,
                        const std::string& grid, const std::string& primary,
                        const std::string& controller) {
  ffr::closedloop::SimulateOptions o;
  o.scenario = scenario;
  o.output_dir = output_dir;
  o.progress = false;
  o.grid = grid;
  o.primary = primary;
  o.controller = controller;
  return ffr::closedloop::simulate(o);
}

}  // namespace

PYBIND11_MODULE(_ffr, m) {
  m.doc() = "ffr's pipeline stages on files (the package ffr wraps them; docs/python.md)";
  // Both are raised with the library's one-line message as their only argument.
  py::register_exception<ffr::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<ffr::NumericalError>(m, "NumericalError", PyExc_RuntimeError);
  py::register_exception<ffr::RuntimeError>(m, "RuntimeError", PyExc_OSError);
  // The stages release the GIL: they run seconds, touch no Python object and may use threads.
  const auto nogil = py::call_guard<py::gil_scoped_release>();
  m.def("build_model", &py_build_model, py::arg("grid"), nogil,
        "ffr build-model GRID: the ffr.model/1 JSON text");
  m.def("reduce_model", &py_reduce_model, py::arg("grid"), py::arg("settings") = "",
        py::arg("order") = 0, nogil, "ffr reduce-model GRID [--settings S] [--order R]: ffr.reduced/1 JSON text");
  m.def("design_primary", &py_design_primary, py::arg("grid"), py::arg("settings") = "",
        py::arg("starts") = 0, py::arg("seed") = -1, nogil,
        "ffr design-primary GRID [--settings S] [--starts N] [--seed K]: ffr.primary/1 JSON text");
  m.def("design_controller", &py_design_controller, py::arg("reduced"), py::arg("primary"),
        py::arg("mpc"), py::arg("reference_solve") = true, nogil,
        "ffr design-controller --reduced R --primary P --mpc M: ffr.controller/1 JSON text");
  m.def("simulate", &py_simulate, py::arg("scenario"), py::arg("output_dir"), py::arg("grid") = "",
        py::arg("primary") = "", py::arg("controller") = "", nogil,
        "ffr simulate SCENARIO -o OUTDIR [--grid G] [--primary P] [--controller C]: writes the run "
        "folder, returns the report");
}
