// A numeric CSV table read by column name: the input format of `ecompass calibrate` and
// `ecompass fuse`, and the output of `ecompass decode` and `ecompass sim`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "atomic_file.hpp"

namespace ecompass::cli {

struct CsvTable {
  std::vector<std::string> header;
  // Column-major values. An empty cell, "nan" or "NaN" reads as NaN; callers decide whether
  // NaN is allowed (CsvTable::first_nan helps report it).
  std::vector<std::vector<double>> columns;
  // 1-based file line of each row, for error messages.
  std::vector<std::size_t> lines;
  // Time columns (CsvReadOptions::time_columns) as exact nanoseconds, parsed from the decimal
  // text (a double keeps only ~0.2 us of an epoch stamp). `columns` holds them in seconds too.
  std::map<std::string, std::vector<std::int64_t>, std::less<>> times_ns;

  std::size_t rows() const { return lines.size(); }
  // Index of the column called `name`, if present.
  std::optional<std::size_t> find(std::string_view name) const;
  // The column called `name`; throws std::out_of_range naming it when absent.
  const std::vector<double>& column(std::string_view name) const;
  // Comma-separated list of the names in `names` that are not columns (empty if all present).
  std::string missing(const std::vector<std::string>& names) const;
  // Row index of the first NaN in column `name`, if any.
  std::optional<std::size_t> first_nan(std::string_view name) const;
};

struct CsvReadOptions {
  // Columns holding time in seconds (the project's time rules, README "Time"): parsed exactly to
  // ns, each within [0, 2100-01-01]; an out-of-range or non-numeric cell is an error naming it.
  std::vector<std::string> time_columns = {"t_s"};
  // Bounds that keep a hostile file from hanging or exhausting the reader.
  std::size_t max_columns = 1024;
  std::size_t max_line_bytes = 64 * 1024;
};

// Reads a comma-separated file with a header line. Errors ("PATH:LINE: what is wrong") name the
// file and line: missing file,
// empty file, duplicate column names, a row with the wrong number of cells, a non-numeric cell,
// a line or header beyond the bounds in `options`. A UTF-8 byte-order mark is skipped.
Expected<CsvTable> read_csv(const std::string& path, const CsvReadOptions& options = {});

// Writes rows as CSV with `header`, through a temporary file that is fsync'ed and renamed over
// `path`, so a reader never sees a half-written file. NaN values are written as empty cells.
Expected<void> write_csv_atomically(const std::string& path, const std::vector<std::string>& header,
                                    const std::vector<std::vector<double>>& columns,
                                    int precision = 9);

// The CSV text of `columns` under `header` (`precision` significant digits, NaN as an empty
// cell). Time columns (`times_ns`, keyed by column index) are written exactly from nanoseconds
// with 9 decimals and replace the double column of that index. Throws std::invalid_argument on
// columns of different length.
std::string format_csv(const std::vector<std::string>& header,
                       const std::vector<std::vector<double>>& columns, int precision,
                       const std::map<std::size_t, std::vector<std::int64_t>>& times_ns = {});

// The pieces of format_csv, for a table written row by row: the header line, and one value
// (`precision` significant digits, nothing for NaN) without its separator.
void append_csv_header(std::string& out, const std::vector<std::string>& header);
void append_csv_cell(std::string& out, double value, int precision);

}  // namespace ecompass::cli
