#pragma once
/// @file mat_export.hpp
/// `ffr export ARTIFACT... -o FILE.mat` (docs/matlab.md): the artifacts and run folders as one
/// MATLAB file (level 5, uncompressed; libmatio), one struct per input, named by its kind:
/// model (ffr.model/1), reduced (ffr.reduced/1), primary (ffr.primary/1), controller
/// (ffr.controller/1) and run (a run folder: metrics.json with timeseries.csv or
/// timeseries.npy and mpc_log.csv). A second input of a kind is named kind_2, then kind_3.
/// Design-time tooling: the run-time group does not link it.
#include <string>
#include <vector>

namespace ffr::matexport {

struct ExportOptions {
  std::vector<std::string> inputs;  ///< artifact files (kind by their "schema") or run folders
  std::string output;               ///< FILE.mat
  bool accept_edited = false;       ///< read artifacts edited since ffr wrote them
};

/// Reads every input (all before anything is written), builds the structs and writes the file
/// atomically. Returns the report: one line per variable. Throws InputError (bad input, output
/// refused) or NumericalError; the output is then left as it was.
std::string export_mat(const ExportOptions& options);

}  // namespace ffr::matexport
