// ffr export ARTIFACT... -o FILE.mat: the artifacts and run folders as one MATLAB file
// (lib/export/mat_export.hpp, docs/matlab.md).
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "export/mat_export.hpp"

namespace ffr::tools {

void register_export(CLI::App& app) {
  auto opts = std::make_shared<matexport::ExportOptions>();
  auto quiet = std::make_shared<bool>(false);
  CLI::App* sub = app.add_subcommand(
      "export",
      "Write model.json, reduced.json, primary.json, controller.json files and run folders "
      "(any subset, in any order; each recognised by its schema) into one MATLAB .mat file, "
      "one struct per input (docs/matlab.md).");
  sub->add_option("ARTIFACT", opts->inputs, "artifact files (ffr.model/1, ffr.reduced/1, "
                                            "ffr.primary/1, ffr.controller/1) or run folders")
      ->required();
  sub->add_option("-o,--output", opts->output, "the .mat file to write")->required();
  sub->add_flag("--accept-edited", opts->accept_edited,
                "read artifacts whose content no longer matches their recorded payload hash");
  sub->add_flag("-q,--quiet", *quiet, "no report");
  sub->callback([opts, quiet] {
    const std::string report = matexport::export_mat(*opts);
    if (!*quiet) std::fputs(report.c_str(), stdout);
  });
}

}  // namespace ffr::tools
