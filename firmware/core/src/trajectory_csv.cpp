// Reading and writing the trajectory CSV format (set-up only).
#include "armloop/core/impl/trajectory_csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <stdexcept>
#include <string_view>

namespace armloop::detail {
namespace {

// "PATH:LINE:COLUMN: problem"; line or column 0 leaves that part out.
[[noreturn]] void fail(const std::string& path, int line, size_t column,
                       const std::string& problem) {
  std::string where = path;
  if (line > 0) where += ":" + std::to_string(line);
  if (line > 0 && column > 0) where += ":" + std::to_string(column);
  throw std::runtime_error(where + ": " + problem);
}

// Shortest text that reads back as the same double.
std::string format_number(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

std::vector<std::string_view> split_cells(std::string_view line) {
  std::vector<std::string_view> cells;
  size_t begin = 0;
  for (;;) {
    const size_t comma = line.find(',', begin);
    cells.push_back(line.substr(begin, comma == std::string_view::npos ? comma : comma - begin));
    if (comma == std::string_view::npos) return cells;
    begin = comma + 1;
  }
}

std::string join(const std::vector<std::string>& columns) {
  std::string s;
  for (const auto& c : columns) s += (s.empty() ? "" : ",") + c;
  return s;
}

// Locale-independent; accepts an optional leading '+' (from_chars does not).
// Returns what is wrong with the cell, or an empty string.
std::string parse_number(std::string_view cell, double& value) {
  cell = trim(cell);
  if (cell.size() > 1 && cell.front() == '+' && cell[1] != '-' && cell[1] != '+') {
    cell.remove_prefix(1);
  }
  const auto result = std::from_chars(cell.data(), cell.data() + cell.size(), value);
  if (cell.empty() || result.ptr != cell.data() + cell.size() || result.ec == std::errc::invalid_argument) {
    return "is not a number";
  }
  if (result.ec == std::errc::result_out_of_range) return "is out of range for a double";
  if (!std::isfinite(value)) return "is not finite";
  return {};
}

void strip_carriage_return(std::string& line) {
  if (!line.empty() && line.back() == '\r') line.pop_back();
}

void check_header(const std::string& path, const std::string& line,
                  const std::vector<std::string>& columns) {
  const std::string expected = "header must be exactly '" + join(columns) + "'";
  const auto header = split_cells(line);
  for (size_t c = 0; c < std::min(header.size(), columns.size()); ++c) {
    if (header[c] != columns[c]) {
      fail(path, 1, c + 1,
           "column is '" + std::string(header[c]) + "', expected '" + columns[c] + "' (" + expected + ")");
    }
  }
  if (header.size() != columns.size()) {
    fail(path, 1, 0,
         "header has " + std::to_string(header.size()) + " columns, expected " +
             std::to_string(columns.size()) + " (" + expected + ")");
  }
}

}  // namespace

std::vector<std::string> trajectory_csv_columns(int joints) {
  std::vector<std::string> columns{"t"};
  for (const char* prefix : {"q", "dq", "ddq"}) {
    for (int j = 1; j <= joints; ++j) columns.push_back(prefix + std::to_string(j));
  }
  return columns;
}

TrajectoryCsvRows read_trajectory_csv(const std::string& path, int joints) {
  std::ifstream in(path);
  if (!in) fail(path, 0, 0, "cannot open trajectory file");
  const std::vector<std::string> columns = trajectory_csv_columns(joints);

  std::string line;
  if (!std::getline(in, line)) {
    fail(path, 1, 0, "empty file; header must be exactly '" + join(columns) + "'");
  }
  strip_carriage_return(line);
  check_header(path, line, columns);

  TrajectoryCsvRows rows;
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    strip_carriage_return(line);
    if (trim(line).empty()) continue;
    const auto cells = split_cells(line);
    if (cells.size() != columns.size()) {
      fail(path, line_number, 0,
           std::to_string(cells.size()) + " cells, expected " + std::to_string(columns.size()));
    }
    for (size_t c = 0; c < cells.size(); ++c) {
      double value = 0.0;
      const std::string problem = parse_number(cells[c], value);
      if (!problem.empty()) {
        fail(path, line_number, c + 1,
             "'" + std::string(cells[c]) + "' (" + columns[c] + ") " + problem);
      }
      if (c == 0) {
        if (!rows.t.empty() && !(value > rows.t.back())) {
          fail(path, line_number, 1,
               "t = " + format_number(value) + " is not greater than the previous row's t = " +
                   format_number(rows.t.back()) + " (t must be strictly increasing)");
        }
        rows.t.push_back(value);
      } else {
        rows.values.push_back(value);
      }
    }
  }
  if (in.bad()) fail(path, line_number, 0, "read error");
  if (rows.t.size() < 2) {
    fail(path, 0, 0,
         "a trajectory needs at least 2 data rows, found " + std::to_string(rows.t.size()));
  }
  return rows;
}

void write_trajectory_csv_rows(const std::string& path, int joints, const TrajectoryCsvRows& rows) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) fail(path, 0, 0, "cannot open for writing");
  out << join(trajectory_csv_columns(joints)) << '\n';
  const size_t width = 3 * static_cast<size_t>(joints);
  for (size_t i = 0; i < rows.t.size(); ++i) {
    out << format_number(rows.t[i]);
    for (size_t c = 0; c < width; ++c) out << ',' << format_number(rows.values[i * width + c]);
    out << '\n';
  }
  out.flush();
  if (!out) fail(path, 0, 0, "write failed");
}

}  // namespace armloop::detail
