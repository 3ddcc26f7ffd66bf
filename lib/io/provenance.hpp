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

/// An artifact's own file and hash, and the grid it was made for: the grid file and that file's
/// hash when the artifact was made. In memory, `file` is where the artifact is (the path it was
/// read from, or the path it is about to be written to; empty for an artifact only in memory)
/// and `grid_file` is a path usable from the working directory. On disk, recorded input paths
/// are relative to the artifact's own folder (record_path / resolve_recorded_path), so that the
/// checks give the same verdict from any working directory.
struct Provenance {
  std::string file, hash, grid_name, grid_hash, grid_file;
  std::string payload_hash;  ///< the recorded /payload_hash_sha256 (set by the reader)
  bool edited = false;       ///< the content no longer matches it, and that was accepted
};

/// How an artifact is read: `accept_edited` lets a file whose content no longer matches its
/// recorded payload hash through (the consumer records that it did: metrics.json, controller.json).
struct ReadOptions {
  bool accept_edited = false;
};

/// The key of the payload hash in every artifact (reduced.json, primary.json, controller.json).
inline constexpr const char* kPayloadHashKey = "payload_hash_sha256";

/// The canonical text of a JSON value, which the payload hash is taken of: objects with their
/// keys in byte order, `"key":value` pairs and array elements separated by `,` with no white
/// space; strings as JSON strings (UTF-8 as is; `\"`, `\\`, `\b`, `\f`, `\n`, `\r`, `\t`,
/// other control characters `\u00xx`); every number as the double it denotes, printed with
/// printf's `%.17g` (so 1, 1.0 and 1e0 are the same); `true`, `false`, `null`.
std::string canonical_json(const nlohmann::json& value);

/// SHA-256 (io::sha256_hex) of canonical_json(content) with the top-level
/// payload_hash_sha256 member left out. `content` is the artifact's document with its volatile
/// fields removed by the caller (primary.json: every start's time_s; the other artifacts have
/// none).
std::string payload_hash(const nlohmann::json& content);

/// Checks the artifact's recorded payload hash after its reader has validated everything else:
/// InputError if /payload_hash_sha256 is missing (an artifact written before ffr recorded it)
/// or not a string, or, unless options.accept_edited, if it is not payload_hash(content) (the
/// file was edited). `rerun` is the command that makes the artifact again. Sets out.payload_hash
/// and out.edited.
void check_payload_hash(const nlohmann::json& content, const std::string& path,
                        const std::string& rerun, const ReadOptions& options,
                        std::string& recorded, bool& edited);

/// The path to record for `input` in an artifact written to `artifact_file`: relative to the
/// artifact's folder (lexically, from both absolute paths); `input` unchanged if either is
/// empty.
std::string record_path(const std::string& input, const std::string& artifact_file);

/// The path, usable from the working directory, of a path recorded in the artifact at
/// `artifact_file` (the artifact's folder joined with it, lexically normalised; an absolute
/// recorded path as it is; empty stays empty).
std::string resolve_recorded_path(const std::string& recorded, const std::string& artifact_file);

/// Parses `path`, checks that its "schema" is `schema` and reads /source (grid_name,
/// grid_hash_sha256, grid_file) into `out`, with out.file = path, out.hash the file's hash and
/// out.grid_file resolved (resolve_recorded_path). Throws InputError naming the file and the
/// JSON pointer. The payload hash is checked by the reader at the end (check_payload_hash).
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
/// "/source/reduced/hash_sha256"), `what` the kind of input ("reduced model"), `rerun` the
/// command to run again.
void check_input_not_stale(const std::string& artifact, const std::string& pointer,
                           const std::string& what, const std::string& input_file,
                           const std::string& recorded_hash, const std::string& rerun,
                           std::map<std::string, std::string>* cache = nullptr);

}  // namespace ffr::io
