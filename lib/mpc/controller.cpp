#include "mpc/controller.hpp"

#include <filesystem>
#include <limits>

#include "io/errors.hpp"
#include "io/atomic_write.hpp"
#include "io/hash.hpp"
#include "io/json_writer.hpp"
#include "io/json_matrix.hpp"
#include "io/json_reader.hpp"
#include "io/provenance.hpp"
#include "primary/primary_artifact.hpp"

namespace ffr::mpc {
namespace {

using io::Json;
using io::JsonView;
using io::Range;

const char* embedding_name(PrimaryEmbedding e) {
  return e == PrimaryEmbedding::kTustin ? "tustin" : "exact";
}

// The QP's row kinds as runs {kind, first, count} (1200 strings would dominate the file).
Json row_kind_runs(const std::vector<std::string>& kinds) {
  Json runs = Json::array();
  for (std::size_t i = 0; i < kinds.size();) {
    std::size_t j = i;
    while (j < kinds.size() && kinds[j] == kinds[i]) ++j;
    runs.push_back({{"kind", kinds[i]}, {"first", i}, {"count", j - i}});
    i = j;
  }
  return runs;
}

Json complex_list(const Eigen::VectorXcd& v) {
  Json out = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back({v(i).real(), v(i).imag()});
  return out;
}

std::vector<std::string> names_of(const JsonView& v, std::size_t size) {
  if (!v.json().is_array() || (size != 0 && v.size() != size))
    v.fail("an array of " + (size ? std::to_string(size) : std::string("N")) + " names");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(v.element(i).as_string("a name"));
  return out;
}

// The distributed MPC's region blocks (docs/controller.md "Distributed MPC").
Json distributed_json(const DistributedQp& d) {
  Json blocks = Json::array();
  for (const RegionBlock& b : d.blocks)
    blocks.push_back({{"region", b.region},
                      {"movers", b.movers},
                      {"regions", b.regions},
                      {"lines", b.lines},
                      {"f", io::matrix_to_packed_json(b.f)},
                      {"nu", io::matrix_to_packed_json(b.nu)},
                      {"tie", io::matrix_to_packed_json(b.tie)}});
  return {{"scheme", "cooperative Jacobi: every region minimises the grid's objective over its own "
                     "moves, the others' held; the iterate moves by 1/num_colours of each answer"},
          {"responses", "per region block: the reached regions' frequency (pu) and primary output "
                        "(pu of IBR rating), and the reached tie flows (pu), at steps 0..Omega after "
                        "a unit step of the region's setpoint; indices are 0-based"},
          {"num_colours", d.num_colours},
          {"colours", d.colour},
          {"blocks", blocks}};
}

// An array of integers in [lo, hi] (indices into the controller's regions, lines or states).
std::vector<int> index_list(const JsonView& a, long long lo, long long hi) {
  if (!a.json().is_array()) a.fail("an array of integers");
  std::vector<int> out;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Json& x = a.element(i).json();
    if (!x.is_number_integer() || x.get<long long>() < lo || x.get<long long>() > hi)
      a.element(i).fail("an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    out.push_back(x.get<int>());
  }
  return out;
}

DistributedQp distributed_from_json(const JsonView& v, int N, int L, int Om) {
  DistributedQp d;
  v.expect_object({"scheme", "responses", "num_colours", "colours", "blocks"});
  d.num_regions = N;
  d.num_lines = L;
  d.horizon_steps = Om;
  d.num_colours = static_cast<int>(v.integer_or("num_colours", -1, 1, N));
  if (d.num_colours < 1) v.at("num_colours", "").fail("an integer in [1, " + std::to_string(N) + "]");
  d.colour = index_list(v.at("colours", "an array"), 0, d.num_colours - 1);
  if (static_cast<int>(d.colour.size()) != N) v.at("colours", "").fail("an array of " + std::to_string(N) + " colours");
  const JsonView bl = v.at("blocks", "an array");
  bl.expect_array(static_cast<std::size_t>(N), "an array of " + std::to_string(N) + " region blocks");
  if (static_cast<int>(bl.size()) != N) bl.fail("an array of " + std::to_string(N) + " region blocks");
  for (std::size_t i = 0; i < bl.size(); ++i) {
    const JsonView b = bl.element(i);
    b.expect_object({"region", "movers", "regions", "lines", "f", "nu", "tie"});
    RegionBlock r;
    r.region = static_cast<int>(b.integer_or("region", -1, 0, N - 1));
    if (r.region != static_cast<int>(i)) b.at("region", "").fail(std::to_string(i) + " (the regions' order)");
    r.movers = index_list(b.at("movers", "an array"), 0, N - 1);
    r.regions = index_list(b.at("regions", "an array"), 0, N - 1);
    r.lines = index_list(b.at("lines", "an array"), 0, std::max(0, L - 1));
    const Eigen::Index nr = static_cast<Eigen::Index>(r.regions.size());
    r.f = io::matrix_from_json(b.at("f", "a matrix"), nr, Om + 1);
    r.nu = io::matrix_from_json(b.at("nu", "a matrix"), nr, Om + 1);
    r.tie = io::matrix_from_json(b.at("tie", "a matrix"), static_cast<Eigen::Index>(r.lines.size()), Om + 1);
    d.blocks.push_back(std::move(r));
  }
  check_distributed_qp(d, N, L, Om, v.file());
  return d;
}

Json input_json(const InputRecord& r, const std::string& controller_file) {
  return {{"file", io::record_path(r.file, controller_file)},
          {"hash_sha256", r.hash},
          {"edited_and_accepted", r.edited}};
}

// The document; with `sidecar`, the QP's matrices go into it (the binary sidecar named
// `sidecar_name`) and the document records its size and hash under /qp/binary.
Json controller_json(const Controller& c, std::string* sidecar, const std::string& sidecar_name) {
  auto pack = [sidecar](const Eigen::MatrixXd& m) {
    return sidecar ? io::matrix_to_sidecar_json(m, *sidecar) : io::matrix_to_packed_json(m);
  };
  Json regions = Json::array();
  for (std::size_t i = 0; i < c.region_names.size(); ++i)
    regions.push_back({{"name", c.region_names[i]}, {"ibr_share", c.ibr_share[i]}});
  Json theta = Json::array();
  for (std::size_t i = 0; i < c.theta.size(); ++i) {
    const auto& t = c.theta[i];
    theta.push_back({{"name", c.region_names[i]},
                     {"h_c", t.h_c},
                     {"d_c", t.d_c},
                     {"kbar_d", t.kbar_d},
                     {"gamma", t.gamma}});
  }
  const PredictionModel& pm = c.prediction;
  const CondensedQp& q = c.qp;
  // The per-area observers' assembled matrices are large and mostly zero: by their nonzero
  // entries when that is smaller, else packed.
  auto obs = [&c](const Eigen::MatrixXd& m) { return io::matrix_to_compact_json(m, c.per_area_observers()); };
  Json j{
      {"schema", kControllerSchema},
      {"source",
       {{"grid_name", c.grid_name},
        {"grid_hash_sha256", c.grid_hash},
        {"reduced", input_json(c.reduced, c.file)},
        {"primary", input_json(c.primary, c.file)},
        {"mpc_settings", input_json(c.settings_file, c.file)}}},
      {"f0_hz", c.f0_hz},
      {"regions", regions},
      {"tie_names", c.tie_names},
      {"settings", mpc_config_to_json(MpcConfig{c.settings, c.observer_settings, c.qp_settings, "", ""},
                                      c.region_names)},
      {"observer",
       {{"kind", "continuous-time Kalman-Bucy filter; gain M = Sigma C^T R^-1"},
        {"state_names", c.observer_state_names},
        {"input", "total IBR injection mu = u_prim + u_mpc (pu of IBR rating)"},
        {"outputs", "frequency deviations (pu) then tie-line flows (pu of the system base)"},
        {"A", obs(c.observer_A)},
        {"B_ibr", obs(c.observer_B_ibr)},
        {"C", obs(c.observer_C)},
        {"gain", obs(c.observer_gain)},
        {"error_eigenvalues", complex_list(c.observer_error_eigenvalues)},
        {"detectable", c.detectable}}},
      {"primary",
       {{"converter", primary::converter_to_json(c.converter)}, {"regions", theta}}},
      {"prediction",
       {{"embedding", embedding_name(pm.embedding)},
        {"dt_s", pm.dt_s},
        {"num_reduced_states", pm.num_reduced_states},
        {"state_layout",
         pm.embedding == PrimaryEmbedding::kExact
             ? "[reduced states; per region the continuous primary states (z_d, z_c)]"
             : "[reduced states; per region the two Tustin filter states]"},
        {"Phi", io::matrix_to_compact_json(pm.Phi)},
        {"Gamma_u", io::matrix_to_compact_json(pm.Gamma_u)},
        {"Gamma_d", io::matrix_to_compact_json(pm.Gamma_d)},
        {"C_f", io::matrix_to_compact_json(pm.C_f)},
        {"C_t", io::matrix_to_compact_json(pm.C_t)},
        {"C_nu", io::matrix_to_compact_json(pm.C_nu)},
        {"prediction_error_hz",
         {{"exact", c.prediction_error_exact_hz},
          {"tustin", c.prediction_error_tustin_hz},
          {"test", "largest |f_pred - f_continuous| over the horizon, -0.02 pu step in each "
                   "region in turn, u = 0, from rest"}}}}}};
  if (c.per_area_observers()) {
    j["observer"]["kind"] = "per-area Kalman-Bucy filters (docs/area_observers.md): A = F, gain = K, C = 0";
    j["observer"]["state_index"] = c.observer_state_index;
    j["observer"]["tie_state_index"] = c.tie_state_index;
    j["observer"]["tie_output_index"] = c.tie_output_index;
  }
  if (c.is_distributed()) {
    j["distributed"] = distributed_json(c.distributed);
  } else {
    j["qp"] = Json{
        {"num_variables", q.num_variables()},
        {"num_constraints", q.num_constraints()},
        {"num_parameters", q.num_parameters()},
        {"num_moves", q.num_moves},
        {"num_slacks", q.num_slacks},
        {"variables", "[du_0 .. du_{Omega-1} (region order); eps_f (N); eps_r (N); eps_t (L); "
                      "eps_u (N)]"},
        {"parameters", "[xi_0; dP_hat (N); u_{-1} (N)]"},
        {"form", "min 1/2 v'Hv + (G p + c)'v  s.t.  lower - E p <= A v <= upper - E p"},
        {"row_kinds", row_kind_runs(q.row_kind)},
        {"H", pack(q.H)},
        {"G", pack(q.G)},
        {"c", pack(q.c)},
        {"A", pack(q.A)},
        {"E", pack(q.E)},
        {"lower", pack(q.lower)},
        {"upper", pack(q.upper)}};
  }
  if (c.record) {
    if (c.record->contains("observer"))
      for (const auto& [k, v] : c.record->at("observer").items()) j["observer"][k] = v;
    if (c.record->contains("test_solves")) j["test_solves"] = c.record->at("test_solves");
    // Present only when designed so (a "none" controller without a certificate has neither).
    for (const char* k : {"terminal", "closed_loop_certificate"})
      if (c.record->contains(k)) j[k] = c.record->at(k);
  }
  if (sidecar && !c.is_distributed())
    j["qp"]["binary"] = {{"file", sidecar_name},
                         {"bytes", sidecar->size()},
                         {"sha256", io::sha256_hex(*sidecar)}};
  j[io::kPayloadHashKey] = io::payload_hash(j);
  return j;
}

}  // namespace

Json to_json(const Controller& c) { return controller_json(c, nullptr, ""); }

std::string sidecar_path(const std::string& controller_path) {
  const std::string ext = ".json";
  if (controller_path.size() > ext.size() &&
      controller_path.compare(controller_path.size() - ext.size(), ext.size(), ext) == 0)
    return controller_path.substr(0, controller_path.size() - ext.size()) + ".qp.bin";
  return controller_path + ".qp.bin";
}

std::string write_controller(const Controller& c, bool inline_qp) {
  if (inline_qp || c.is_distributed()) {  // the distributed blocks are small: one file
    io::write_json_atomic(c.file, to_json(c));
    return "";
  }
  const std::string path = sidecar_path(c.file);
  std::string sidecar;
  const Json doc = controller_json(c, &sidecar, std::filesystem::path(path).filename().string());
  const std::string text = io::checked_json_text(c.file, doc, 1);  // refused before writing
  io::write_file_atomic(path, sidecar);
  io::write_file_atomic(c.file, text);
  return path;
}

Controller read_controller(const std::string& path, const io::ReadOptions& options) {
  Controller c;
  const Json doc = io::parse_json_file(path, c.hash);
  JsonView root(doc, path);
  io::check_schema(root, kControllerSchema);
  c.file = path;
  const JsonView src = root.at("source", "an object");
  c.grid_name = src.name("grid_name");
  c.grid_hash = src.string("grid_hash_sha256", "a string");
  auto input = [&](const char* key) {
    const JsonView v = src.at(key, "an object");
    return InputRecord{io::resolve_recorded_path(v.string("file", "a file name"), path),
                       v.string("hash_sha256", "a hash"),
                       v.boolean_or("edited_and_accepted", false)};
  };
  c.reduced = input("reduced");
  c.primary = input("primary");
  c.settings_file = input("mpc_settings");
  c.f0_hz = root.number("f0_hz", Range::open_closed(0.0, 1000.0), "Hz");
  const JsonView regions = root.at("regions", "an array");
  regions.expect_array(1, "a non-empty array of regions");
  for (std::size_t i = 0; i < regions.size(); ++i) {
    c.region_names.push_back(regions.element(i).name("name"));
    c.ibr_share.push_back(regions.element(i).number("ibr_share", Range::closed(0.0, 1.0), ""));
  }
  const Eigen::Index N = static_cast<Eigen::Index>(c.region_names.size());
  c.tie_names = names_of(root.at("tie_names", "an array of names"), 0);
  const Eigen::Index L = static_cast<Eigen::Index>(c.tie_names.size());

  // Settings: the resolved values, every key required, by the rules of the ffr.mpc/1 loader.
  MpcConfig config;
  read_mpc_config(root.at("settings", "an object"), c.region_names, SettingsKeys::kRequired,
                  config);
  c.settings = config.mpc;
  c.observer_settings = config.observer;
  c.qp_settings = config.qp;
  const MpcSettings& s = c.settings;

  // Observer.
  const JsonView ob = root.at("observer", "an object");
  c.observer_A = io::matrix_from_json(ob.at("A", "a square matrix"));
  const Eigen::Index nz = c.observer_A.rows();
  if (c.observer_A.cols() != nz) ob.at("A", "").fail("a square matrix");
  c.observer_B_ibr = io::matrix_from_json(ob.at("B_ibr", "a matrix"), nz, N);
  c.observer_C = io::matrix_from_json(ob.at("C", "a matrix"), N + L, nz);
  c.observer_gain = io::matrix_from_json(ob.at("gain", "a matrix"), nz, N + L);
  c.observer_state_names = names_of(ob.at("state_names", "names"), static_cast<std::size_t>(nz));
  if (ob.has("state_index")) {
    // Per-area observers: every x-hat entry either from z or from a measured tie flow, once.
    c.observer_state_index = index_list(ob.at("state_index", "an array"), 0, 1000000);
    c.tie_state_index = index_list(ob.at("tie_state_index", "an array"), 0, 1000000);
    c.tie_output_index = index_list(ob.at("tie_output_index", "an array"), 0, N + L - 1);
    if (static_cast<Eigen::Index>(c.observer_state_index.size()) != nz - N)
      ob.at("state_index", "").fail(std::to_string(nz - N) + " indices (the observer's region states)");
    if (c.tie_state_index.size() != c.tie_output_index.size())
      ob.at("tie_output_index", "").fail(std::to_string(c.tie_state_index.size()) + " indices (one per tie state)");
    const std::size_t n_xhat = c.observer_state_index.size() + c.tie_state_index.size();
    std::vector<char> seen(n_xhat, 0);
    for (const std::vector<int>* v : {&c.observer_state_index, &c.tie_state_index})
      for (int x : *v) {
        if (static_cast<std::size_t>(x) >= n_xhat || seen[static_cast<std::size_t>(x)])
          ob.at("state_index", "").fail("indices covering the " + std::to_string(n_xhat) + " reduced states once each");
        seen[static_cast<std::size_t>(x)] = 1;
      }
  }
  const JsonView det = ob.at("detectable", "true");
  if (!det.json().is_boolean() || !det.json().get<bool>())
    det.fail("true (a controller is only written for a detectable pair)");
  c.detectable = true;
  const JsonView eig = ob.at("error_eigenvalues", "an array");
  if (!eig.json().is_array() || static_cast<Eigen::Index>(eig.size()) != nz)
    eig.fail("an array of " + std::to_string(nz) + " [re, im] pairs");
  c.observer_error_eigenvalues.resize(nz);
  for (std::size_t i = 0; i < eig.size(); ++i) {
    const Eigen::VectorXd v = io::vector_from_json(eig.element(i), 2);
    c.observer_error_eigenvalues(static_cast<Eigen::Index>(i)) = {v(0), v(1)};
    if (!(v(0) < 0.0)) eig.element(i).fail("an eigenvalue with a negative real part");
  }

  // Primary filters.
  const JsonView pr = root.at("primary", "an object");
  c.converter = primary::read_converter(pr.at("converter", "an object"));
  const JsonView th = pr.at("regions", "an array");
  if (!th.json().is_array() || static_cast<Eigen::Index>(th.size()) != N)
    th.fail("an array of " + std::to_string(N) + " regions");
  for (std::size_t i = 0; i < th.size(); ++i) {
    const JsonView r = th.element(i);
    if (r.name("name") != c.region_names[i])
      r.at("name", "").fail("\"" + c.region_names[i] + "\" (the regions' order)");
    c.theta.push_back(primary::read_theta(r));
  }

  // Prediction.
  const JsonView pv = root.at("prediction", "an object");
  PredictionModel& pm = c.prediction;
  pm.embedding = pv.choice_or("embedding", "exact", {"exact", "tustin"}) == "tustin"
                     ? PrimaryEmbedding::kTustin
                     : PrimaryEmbedding::kExact;
  if (pm.embedding != s.embedding)
    pv.at("embedding", "").fail("the embedding named in /settings/primary_embedding");
  pm.dt_s = pv.number("dt_s", Range::open_closed(0.0, 60.0), "s");
  if (pm.dt_s != s.dt_s) pv.at("dt_s", "").fail("/settings/dt_s");
  const Eigen::Index n_xhat = nz - N + static_cast<Eigen::Index>(c.tie_state_index.size());
  pm.num_reduced_states =
      static_cast<int>(pv.integer_or("num_reduced_states", -1, 1, n_xhat));
  if (pm.num_reduced_states != n_xhat)
    pv.at("num_reduced_states", "").fail(std::to_string(n_xhat) + " (the observer's x-hat)");
  pm.Phi = io::matrix_from_json(pv.at("Phi", "a square matrix"));
  const Eigen::Index nxi = pm.Phi.rows();
  if (pm.Phi.cols() != nxi || nxi != pm.num_reduced_states + 2 * N)
    pv.at("Phi", "").fail("a square matrix of the reduced states plus 2 per region");
  pm.Gamma_u = io::matrix_from_json(pv.at("Gamma_u", "a matrix"), nxi, N);
  pm.Gamma_d = io::matrix_from_json(pv.at("Gamma_d", "a matrix"), nxi, N);
  pm.C_f = io::matrix_from_json(pv.at("C_f", "a matrix"), N, nxi);
  pm.C_t = io::matrix_from_json(pv.at("C_t", "a matrix"), L, nxi);
  pm.C_nu = io::matrix_from_json(pv.at("C_nu", "a matrix"), N, nxi);
  const JsonView pe = pv.at("prediction_error_hz", "an object");
  c.prediction_error_exact_hz = pe.number("exact", Range::nonnegative(), "Hz");
  c.prediction_error_tustin_hz = pe.number("tustin", Range::nonnegative(), "Hz");

  if (c.is_distributed()) {
    if (root.has("qp")) root.at("qp", "").fail_message("is present; expected no centralised QP with \"architecture\": \"distributed\"");
    c.distributed = distributed_from_json(root.at("distributed", "an object"), static_cast<int>(N),
                                          static_cast<int>(L), s.horizon_steps);
    io::check_payload_hash(doc, path,
                           "ffr design-controller --reduced " + c.reduced.file + " --primary " +
                               c.primary.file + " --mpc " + c.settings_file.file + " -o " + path,
                           options, c.payload_hash, c.edited);
    Json record = Json::object();
    const Json& observer = doc.at("observer");
    for (const char* k : {"Q", "R", "Sigma", "riccati_relative_residual", "certificate", "areas"})
      if (observer.contains(k)) record["observer"][k] = observer.at(k);
    if (doc.contains("test_solves")) record["test_solves"] = doc.at("test_solves");
    c.record = std::make_shared<const Json>(std::move(record));
    return c;
  }
  // QP.
  const JsonView qj = root.at("qp", "an object");
  CondensedQp& q = c.qp;
  const Eigen::Index nv = qj.integer_or("num_variables", -1, 1, 100000000);
  const Eigen::Index m = qj.integer_or("num_constraints", -1, 0, 100000000);
  const Eigen::Index np = qj.integer_or("num_parameters", -1, 1, 100000000);
  if (np != nxi + 2 * N) qj.at("num_parameters", "").fail(std::to_string(nxi + 2 * N));
  q.num_moves = static_cast<int>(qj.integer_or("num_moves", -1, 1, 100000000));
  q.num_slacks = static_cast<int>(qj.integer_or("num_slacks", -1, 0, 100000000));
  if (q.num_moves != N * s.horizon_steps)
    qj.at("num_moves", "").fail(std::to_string(N * s.horizon_steps) + " (regions x horizon)");
  if (q.num_moves + q.num_slacks != nv)
    qj.at("num_slacks", "").fail(std::to_string(nv - q.num_moves) + " (variables - moves)");
  // The binary sidecar (written by default): read whole, its size and SHA-256 checked against
  // the record (which the payload hash covers) before any matrix is taken from it.
  std::string sidecar_bytes;
  io::MatrixSidecar sidecar;
  const io::MatrixSidecar* from = nullptr;
  if (qj.json().contains("binary")) {
    const JsonView b = qj.at("binary", "an object");
    b.expect_object({"file", "bytes", "sha256"});
    const std::string name = b.string("file", "a file name beside controller.json");
    if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
      b.at("file", "").fail("the name of a file beside " + path + " (no folder)");
    const long long bytes = b.integer_or("bytes", -1, 0, 1LL << 40);
    if (bytes < 0) b.at("bytes", "").fail("a byte count");
    const std::string want = b.string("sha256", "64 hex digits");
    const std::string file =
        (std::filesystem::path(path).parent_path() / name).lexically_normal().string();
    const std::string rerun = "re-run ffr design-controller --reduced " + c.reduced.file +
                              " --primary " + c.primary.file + " --mpc " + c.settings_file.file +
                              " -o " + path;
    try {
      sidecar_bytes = io::read_input_file(file, "the controller's binary sidecar");
    } catch (const InputError& e) {
      throw InputError(path + ": /qp/binary/file: " + e.what() +
                       "; expected the binary sidecar written with this file (copy the two "
                       "together, or " + rerun + ")");
    }
    if (static_cast<long long>(sidecar_bytes.size()) != bytes)
      b.at("bytes", "").fail_message("is " + std::to_string(bytes) + " but " + file + " has " +
                                     std::to_string(sidecar_bytes.size()) +
                                     " bytes; expected the sidecar written with this file (" +
                                     rerun + ")");
    const std::string got = io::sha256_hex(sidecar_bytes);
    if (got != want)
      b.at("sha256", "").fail_message("got \"" + want + "\" but " + file + " hashes to \"" +
                                      got + "\"; expected the sidecar written with this file (" +
                                      rerun + ")");
    sidecar.bytes = &sidecar_bytes;
    sidecar.file = file;
    from = &sidecar;
  }
  q.H = io::matrix_from_json_or_sidecar(qj.at("H", "a matrix"), from, nv, nv);
  q.G = io::matrix_from_json_or_sidecar(qj.at("G", "a matrix"), from, nv, np);
  q.c = io::matrix_from_json_or_sidecar(qj.at("c", "a matrix"), from, nv, 1);
  q.A = io::matrix_from_json_or_sidecar(qj.at("A", "a matrix"), from, m, nv);
  q.E = io::matrix_from_json_or_sidecar(qj.at("E", "a matrix"), from, m, np);
  q.lower = io::matrix_from_json_or_sidecar(qj.at("lower", "a matrix"), from, m, 1, true);
  q.upper = io::matrix_from_json_or_sidecar(qj.at("upper", "a matrix"), from, m, 1, true);
  // ±Infinity is a one-sided bound: -Infinity below, +Infinity above, never the other way (a
  // row that no point can meet, which the solver would only find at run time).
  for (Eigen::Index i = 0; i < m; ++i) {
    if (q.lower(i) == std::numeric_limits<double>::infinity())
      qj.at("lower", "").fail_message("row " + std::to_string(i) +
                                      ": got +Infinity; expected a finite number or "
                                      "-Infinity (a lower bound; +Infinity is a row no point "
                                      "meets)");
    if (q.upper(i) == -std::numeric_limits<double>::infinity())
      qj.at("upper", "").fail_message("row " + std::to_string(i) +
                                      ": got -Infinity; expected a finite number or "
                                      "+Infinity (an upper bound; -Infinity is a row no point "
                                      "meets)");
    if (q.lower(i) > q.upper(i))
      qj.at("lower", "").fail_message("row " + std::to_string(i) + " has lower > upper");
  }
  const JsonView runs = qj.at("row_kinds", "an array");
  runs.expect_array(0, "an array of {kind, first, count}");
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const JsonView r = runs.element(i);
    const std::string kind = r.string("kind", "a constraint kind");
    const long long count = r.integer_or("count", 0, 1, m);
    for (long long k = 0; k < count; ++k) q.row_kind.push_back(kind);
  }
  if (static_cast<Eigen::Index>(q.row_kind.size()) != m)
    runs.fail_message("covers " + std::to_string(q.row_kind.size()) + " rows; expected " +
                      std::to_string(m));
  // Last, once everything else is known to be well formed: an in-range edit (an observer gain,
  // one QP entry) is caught here.
  io::check_payload_hash(doc, path,
                         "ffr design-controller --reduced " + c.reduced.file + " --primary " +
                             c.primary.file + " --mpc " + c.settings_file.file + " -o " + path,
                         options, c.payload_hash, c.edited);
  // H and A are identified by the file they came from (hashing them again costs as much).
  q.structure_id = io::hash_prefix_u64(c.hash) | 1ULL;
  // The design record: the observer design's matrices and certificate, the test solves.
  Json record = Json::object();
  const Json& observer = doc.at("observer");
  for (const char* k : {"Q", "R", "Sigma", "riccati_relative_residual", "certificate"})
    if (observer.contains(k)) record["observer"][k] = observer.at(k);
  if (doc.contains("test_solves")) record["test_solves"] = doc.at("test_solves");
  for (const char* k : {"terminal", "closed_loop_certificate"})
    if (doc.contains(k)) record[k] = doc.at(k);
  c.record = std::make_shared<const Json>(std::move(record));
  return c;
}

}  // namespace ffr::mpc
