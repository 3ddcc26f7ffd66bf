#pragma once
/// @file csv.hpp
/// CSV text of uniformly sampled columns: the header line as given, then one row per sample
/// with t = k dt (%.6g) and each column (%.10g).
#include <string>
#include <vector>

namespace ffr::io {

/// Appends v as printf's "%.10g" would write it (std::to_chars: the same text, several times
/// faster, no locale). Throws NumericalError if v is not finite: no output table holds "nan" or
/// "inf" (the writers prefix the message with the file, io::checked_table_text).
void append_number(std::string& out, double v);

/// @param header   the full header line without the newline (first column: the time)
/// @param columns  equally long columns
std::string uniform_columns_csv(const std::string& header, double dt_s,
                                const std::vector<std::vector<double>>& columns);

}  // namespace ffr::io
