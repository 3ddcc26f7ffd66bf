#pragma once
/// @file csv.hpp
/// CSV text of uniformly sampled columns: the header line as given, then one row per sample
/// with t = k dt (%.6g) and each column (%.10g).
#include <cstddef>
#include <string>
#include <vector>

namespace ffr::io {

/// A grid name (region, tie-line) as it appears inside a column name of the output tables
/// (timeseries.csv, mpc_log.csv; docs/outputs.md §1): every character other than A-Z, a-z, 0-9
/// and '_' becomes '_' ("Central-Eastern" -> "Central_Eastern"), so that every column is a
/// MATLAB identifier and a numpy field name.
std::string column_name_part(const std::string& name);

/// MATLAB's namelengthmax: the longest identifier it keeps whole.
inline constexpr std::size_t kMaxColumnNameLength = 63;
/// The longest prefix and suffix the writers put around a name ("df_" + name + "_without_ibr_hz"
/// in design-primary's --responses table; "rocof_" + name + "_hz_per_s" has 15).
inline constexpr std::size_t kColumnNameDecoration = 18;
/// The longest region or tie-line name whose columns stay within kMaxColumnNameLength (45).
inline constexpr std::size_t kMaxColumnNamePart = kMaxColumnNameLength - kColumnNameDecoration;

/// Appends v as printf's "%.10g" would write it (std::to_chars: the same text, several times
/// faster, no locale). Throws NumericalError if v is not finite: no output table holds "nan" or
/// "inf" (the writers prefix the message with the file, io::checked_table_text).
void append_number(std::string& out, double v);

/// A table of named columns of doubles, row after row (values.size() = rows × names.size()).
struct Table {
  std::vector<std::string> names;
  std::vector<double> values;
  std::size_t rows() const { return names.empty() ? 0 : values.size() / names.size(); }
};

/// The CSV text: the names joined by commas, then one line per row, each number as
/// append_number writes it. Throws NumericalError at a non-finite number.
std::string table_csv(const Table& table);

/// The same table as a NumPy .npy file (format 1.0): a one-dimensional structured array of
/// rows() records with one little-endian float64 field per column, in order, named as the CSV
/// columns (numpy.load(f)["t_s"]). Full double precision. Throws NumericalError at a
/// non-finite number, as table_csv.
std::string table_npy(const Table& table);

/// @param header   the full header line without the newline (first column: the time)
/// @param columns  equally long columns
std::string uniform_columns_csv(const std::string& header, double dt_s,
                                const std::vector<std::vector<double>>& columns);

}  // namespace ffr::io
