% check_export.m MAT DIR: Octave loads the file `ffr export` wrote (tests/export/export_test.sh)
% and compares every exported quantity with the JSON artifacts and the run files in DIR, read
% here with jsondecode and dlmread; then checks the exported systems against independent oracles.
% Exit 0 if all agree, 1 with one line per difference. Run by octave-cli (no packages needed).
%
% Tolerances (each relative to the largest magnitude of the reference, with an absolute floor):
%  PARSE_TOL = 1e-14: the .mat holds the doubles ffr parsed from the JSON (correctly rounded);
%    Octave's jsondecode (RapidJSON's default parser) may be a few ulps away from them.
%  CSV_TOL = 5e-10: timeseries.npy holds the full doubles, timeseries.csv 10 significant digits
%    (%.10g rounds to within half a unit of the 10th digit: 5e-10 relative).
%  SOLVE_TOL = 1e-9: an oracle recomputed by a linear solve or eigenvalues (H of the QP has a
%    condition number of about 1e5; the observer's error modes are well separated).
1;
function r = relerr(a, b)
  a = double(a); b = double(b);
  if ~isequal(size(a), size(b)), r = Inf; return; end
  if isempty(a), r = 0; return; end
  r = max(abs(a(:) - b(:))) / max(1, max(abs(b(:))));
end
function m = b64(x)
  % A packed JSON matrix (base64-f64le-rowmajor), a reference into the controller's binary
  % sidecar (f64le-rowmajor at offset_bytes; docs/controller.md) or an array of rows.
  global SIDECAR
  if isstruct(x) && isfield(x, 'offset_bytes')
    first = x.offset_bytes / 8 + 1;
    m = reshape(SIDECAR(first:first + x.rows * x.cols - 1), x.cols, x.rows)';
  elseif isstruct(x)
    m = reshape(base64_decode(x.data), x.cols, x.rows)';
  else
    m = x;
  end
end

args = argv();
matfile = args{1}; base = args{2};
PARSE_TOL = 1e-14; CSV_TOL = 5e-10; SOLVE_TOL = 1e-9;
S = load(matfile);
rd = @(f) jsondecode(fileread(fullfile(base, f)));
bad = {};
function bad = check(bad, what, err, tol)
  if ~(err <= tol)
    bad{end + 1} = sprintf('%s: relative difference %.3g > %.3g', what, err, tol);
  end
end

% ---- model ------------------------------------------------------------------------------
m = rd('model.json'); M = S.model;
bad = check(bad, 'model.A', relerr(M.A, m.A), PARSE_TOL);
bad = check(bad, 'model.B_disturbance', relerr(M.B_disturbance, m.B_disturbance), PARSE_TOL);
bad = check(bad, 'model.B_ibr', relerr(M.B_ibr, m.B_ibr), PARSE_TOL);
bad = check(bad, 'model.C', relerr(M.C, m.C), PARSE_TOL);
bad = check(bad, 'model.B = [B_disturbance B_ibr]', relerr(M.B, [m.B_disturbance m.B_ibr]), PARSE_TOL);
bad = check(bad, 'model.D = 0', relerr(M.D, zeros(rows(m.C), 2 * m.num_regions)), 0);
if ~isequal(M.state_names(:), m.state_names(:)), bad{end + 1} = 'model.state_names differ'; end
if ~isequal(M.output_names(:), m.output_names(:)), bad{end + 1} = 'model.output_names differ'; end
if numel(M.input_names) ~= 2 * m.num_regions, bad{end + 1} = 'model.input_names: wrong count'; end
% Oracle (docs/outputs.md §2): column i of B_disturbance is 1/(2 H_i), of B_ibr λ_i/(2 H_i), in
% the row of Δf_i, from the regions' inertia and IBR share.
for i = 1:m.num_regions
  g = m.regions(i); row = g.frequency_state + 1;
  bad = check(bad, sprintf('model.B(%d,%d) = 1/(2H)', row, i), relerr(M.B(row, i), 1 / (2 * g.inertia_h_s)), PARSE_TOL);
  bad = check(bad, sprintf('model.B(%d,%d) = lambda/(2H)', row, m.num_regions + i), ...
              relerr(M.B(row, m.num_regions + i), g.ibr_share / (2 * g.inertia_h_s)), PARSE_TOL);
end

% ---- reduced ----------------------------------------------------------------------------
r = rd('reduced.json'); R = S.reduced;
bad = check(bad, 'reduced.A', relerr(R.A, r.A), PARSE_TOL);
bad = check(bad, 'reduced.B', relerr(R.B, [r.B_disturbance r.B_ibr]), PARSE_TOL);
bad = check(bad, 'reduced.C', relerr(R.C, r.C), PARSE_TOL);
for i = 1:numel(r.regions)
  g = r.regions(i); Rg = R.regions(i);
  bad = check(bad, sprintf('reduced.regions(%d).A', i), relerr(Rg.A, g.reduced.A), PARSE_TOL);
  bad = check(bad, sprintf('reduced.regions(%d).hsv', i), relerr(Rg.hsv, g.hsv), PARSE_TOL);
  dc = -Rg.C * (Rg.A \ Rg.B) + Rg.D;  % the SISO region model's DC gain, B a column, C a row
  bad = check(bad, sprintf('reduced.regions(%d) DC gain', i), relerr(dc, g.dc_gain_reduced), SOLVE_TOL);
  % Oracle: the full region's DC gain is 1/β_i (model.json), and balanced truncation keeps
  % |G(0) - Ĝ(0)| within the recorded H-infinity error bound.
  beta = m.regions(i).beta_pu;
  if ~(abs(dc - 1 / beta) <= g.error_bound)
    bad{end + 1} = sprintf('reduced.regions(%d): |DC - 1/beta| = %.3g > error bound %.3g', i, abs(dc - 1 / beta), g.error_bound);
  end
end

% ---- primary ----------------------------------------------------------------------------
p = rd('primary.json'); P = S.primary; c = p.converter;
for i = 1:numel(p.regions)
  g = p.regions(i); F = P.regions(i);
  bad = check(bad, sprintf('primary.regions(%d).gamma', i), relerr(F.gamma, g.gamma), PARSE_TOL);
  bad = check(bad, sprintf('primary.regions(%d).K_eff', i), relerr(F.K_eff, g.k_eff), PARSE_TOL);
  bad = check(bad, sprintf('primary.regions(%d).M_eff', i), relerr(F.M_eff, g.m_eff), PARSE_TOL);
  % Oracle: F_i(s) = (1-γ) K̄_d/(1 + T_d s) + γ (2 H_c s + D_c)/(1 + T_c s) (docs/primary.md), at
  % s = 0 (K_eff) and s = j rad/s, against C (sI - A)^-1 B + D of the exported system.
  for s = [0, 1i, 10i]
    want = (1 - g.gamma) * g.kbar_d / (1 + c.t_d_s * s) + g.gamma * (2 * g.h_c * s + g.d_c) / (1 + c.t_c_s * s);
    got = F.C * ((s * eye(2) - F.A) \ F.B) + F.D;
    bad = check(bad, sprintf('primary.regions(%d) F(%s)', i, num2str(s)), abs(got - want) / max(1, abs(want)), SOLVE_TOL);
  end
end

% ---- controller -------------------------------------------------------------------------
k = rd('controller.json'); K = S.controller; o = k.observer;
global SIDECAR
if isfield(k.qp, 'binary')
  fid = fopen(fullfile(base, k.qp.binary.file), 'r');
  SIDECAR = fread(fid, Inf, 'double', 0, 'ieee-le'); fclose(fid);
end
bad = check(bad, 'controller.observer.A', relerr(K.observer.A, o.A), PARSE_TOL);
bad = check(bad, 'controller.observer.C', relerr(K.observer.C, o.C), PARSE_TOL);
bad = check(bad, 'controller.observer.M', relerr(K.observer.M, o.gain), PARSE_TOL);
bad = check(bad, 'controller.observer.Sigma', relerr(K.observer.Sigma, o.Sigma), PARSE_TOL);
% Oracle: the error eigenvalues are those of A - M C.
ev = sort(eig(K.observer.A - K.observer.M * K.observer.C));
bad = check(bad, 'controller.observer.error_eigenvalues = eig(A - M C)', ...
            relerr(sort(K.observer.error_eigenvalues), ev), SOLVE_TOL);
pr = k.prediction; Pm = K.mpc.prediction;
bad = check(bad, 'controller.mpc.prediction.Phi', relerr(Pm.Phi, b64(pr.Phi)), PARSE_TOL);
bad = check(bad, 'controller.mpc.prediction.Gamma_u', relerr(Pm.Gamma_u, b64(pr.Gamma_u)), PARSE_TOL);
q = k.qp; Q = K.mpc.qp;
for f = {'H', 'G', 'c', 'A', 'E'}
  bad = check(bad, ['controller.mpc.qp.' f{1}], relerr(Q.(f{1}), b64(q.(f{1}))), 0);
end
lo = b64(q.lower); fin = isfinite(lo);
if ~isequal(isfinite(Q.lower), fin), bad{end + 1} = 'controller.mpc.qp.lower: infinite entries differ'; end
bad = check(bad, 'controller.mpc.qp.lower', relerr(Q.lower(fin), lo(fin)), 0);
% Oracle: the unconstrained minimiser of 1/2 v'Hv + (G p + c)'v with the slacks at 0 has the
% moves -H_mm^-1 G_m p (c is zero on the moves).
nm = double(Q.num_moves);
if any(Q.c(1:nm) ~= 0), bad{end + 1} = 'controller.mpc.qp.c is not zero on the moves'; end
Ko = Q.H(1:nm, 1:nm) \ Q.G(1:nm, :);
bad = check(bad, 'controller.mpc.K_unconstrained = H_mm \ G_m', relerr(K.mpc.K_unconstrained, Ko), SOLVE_TOL);
N = numel(k.regions);
bad = check(bad, 'controller.mpc.K0_unconstrained', relerr(K.mpc.K0_unconstrained, Ko(1:N, :)), SOLVE_TOL);
bad = check(bad, 'controller.mpc.settings.dt_s', relerr(K.mpc.settings.dt_s, k.settings.dt_s), 0);

% ---- runs -------------------------------------------------------------------------------
met = jsondecode(fileread(fullfile(base, 'run', 'metrics.json')));
bad = check(bad, 'run.metrics.regions(1).min_deviation_hz', ...
            relerr(S.run.metrics.regions(1).min_deviation_hz, met.regions(1).min_deviation_hz), PARSE_TOL);
fid = fopen(fullfile(base, 'run', 'timeseries.csv')); header = strsplit(fgetl(fid), ','); fclose(fid);
data = dlmread(fullfile(base, 'run', 'timeseries.csv'), ',', 1, 0);
names = fieldnames(S.run.timeseries);
if ~isequal(names(:), header(:)), bad{end + 1} = 'run.timeseries: the fields are not the CSV columns in order'; end
for j = 1:numel(header)
  bad = check(bad, ['run.timeseries.' header{j}], relerr(S.run.timeseries.(header{j}), data(:, j)), PARSE_TOL);
  bad = check(bad, ['run_npy.timeseries.' header{j} ' vs CSV'], relerr(S.run_2.timeseries.(header{j}), data(:, j)), CSV_TOL);
end
st = S.run.mpc_log.status;
if ~iscellstr(st) || ~all(ismember(st, {'solved', 'infeasible', 'max_iterations', 'numerical_error', 'non_finite_estimate'}))
  bad{end + 1} = 'run.mpc_log.status is not a cell of statuses';
end

for j = 1:numel(bad), fprintf('%s\n', bad{j}); end
if isempty(bad)
  fprintf('check_export.m: model, reduced, primary, controller and 2 runs agree\n');
end
exit(~isempty(bad));
