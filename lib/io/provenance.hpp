#pragma once
/// @file provenance.hpp
/// Where an artifact came from, and the checks that it still matches its inputs. Every artifact
/// (reduced.json, primary.json, controller.json) records its own file and content hash and the
/// grid it was made for; a reader fills a Provenance, and the consumers check it before use.
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace ffr::io {

class JsonView;

/// An artifact's own file and hash (set by its reader), and the grid it was made for: the grid
/// file as it was named when the artifact was made, and that file's hash then.
struct Provenance {
  std::string file, hash, grid_name, grid_hash, grid_file;
};

/// Parses `path`, checks that its "schema" is `schema` and reads /source (grid_name,
/// grid_hash_fnv1a64, grid_file) into `out`, with out.file = path and out.hash the file's hash.
/// Throws InputError naming the file and the JSON pointer.
nlohmann::json open_artifact(const std::string& path, const char* schema, Provenance& out);

/// Requires `value`'s "schema" to be `schema`.
void check_schema(const JsonView& root, const char* schema);

/// An array of exactly `size` strings (names of states, outputs, ties).
std::vector<std::string> read_names(const JsonView& v, std::size_t size);

/// The hash of `path`'s bytes now, or an empty string if `path` is empty or names no readable
/// file (a recorded input that was moved or deleted cannot be checked). With `cache`, each path
/// is hashed once.
std::string current_file_hash(const std::string& path,
                              std::map<std::string, std::string>* cache = nullptr);

/// Staleness: throws InputError if the grid file the artifact was made from (grid_file) is
/// present and its hash is no longer the recorded one. The message names the artifact, the
/// field, both hashes, the grid file and `rerun`, the command that makes the artifact again.
void check_grid_not_stale(const Provenance& artifact, const std::string& rerun,
                          std::map<std::string, std::string>* cache = nullptr);

/// Staleness of a recorded input: throws InputError if `input_file` is present and its hash is
/// no longer `recorded_hash`. `artifact` and `pointer` name the record ("controller.json",
/// "/source/reduced/hash_fnv1a64"), `what` the kind of input ("reduced model"), `rerun` the
/// command to run again.
void check_input_not_stale(const std::string& artifact, const std::string& pointer,
                           const std::string& what, const std::string& input_file,
                           const std::string& recorded_hash, const std::string& rerun,
                           std::map<std::string, std::string>* cache = nullptr);

}  // namespace ffr::io
