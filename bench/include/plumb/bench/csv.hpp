// Text helpers the study tools share: CSV lines without quoting (the tools' own CSVs have
// none), whole files, and numbers that may be missing.
#pragma once

#include <string>
#include <vector>

namespace plumb::bench {

// The cells of one CSV line; a trailing comma is a trailing empty cell.
std::vector<std::string> split_csv(const std::string& line);
// A CSV file (scans.csv and the like) as text cells with its header, columns found by name.
struct CsvTable {
    std::vector<std::string> header;
    std::vector<std::vector<std::string>> rows;
    // The index of column `name`, -1 when there is none.
    int col(const std::string& name) const;
};
// Reads `path` into *t, skipping empty lines and rows of another width (a torn last line of a
// killed run); false when the file cannot be opened or is empty.
bool read_csv_table(const std::string& path, CsvTable* t);

// The whole file at `path` into *out; false when it cannot be opened.
bool read_text(const std::string& path, std::string* out);
// Writes `text` to PATH.tmp.<pid>, flushes it to disk and renames it over `path`, so a reader
// (or a resume after a kill) sees the old file or the whole new one, never a torn one. False,
// with nothing left behind, when any step fails.
bool write_text_atomic(const std::string& path, const std::string& text);
// The number at the start of `s`, NaN when there is none (an empty or "nan" cell).
double to_double(const std::string& s);

}  // namespace plumb::bench
