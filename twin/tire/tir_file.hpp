#pragma once
// Reader of tire property files (.tir, the TNO/ADAMS "TYDEX" property file format of the
// Magic Formula): sections "[NAME]", entries "KEY = VALUE", comments from '$' or '!' to
// the end of the line (outside quotes), quoted strings '...' or "...", numbers. Sections
// that hold tables or that the twin does not read ([SHAPE], [MDI_HEADER]...) are skipped
// with a warning. Malformed lines of the sections the twin reads are errors naming the
// file and line. Both LF and CRLF files are read.
#include <map>
#include <string>
#include <vector>

#include "twin/tire/tire.hpp"

namespace twin::tire {

struct TirEntry {
  std::string key;
  std::string text;        // the value as written (quotes removed)
  bool quoted = false;     // the value was a quoted string
  bool is_number = false;  // the value parsed completely as a number
  double number = 0.0;     // the value, when is_number
  int line = 0;            // 1-based line of the entry
};

struct TirSection {
  std::string name;
  int line = 0;  // line of the header
  std::map<std::string, TirEntry> entries;
};

struct TirFile {
  std::string path;  // file name used in messages
  int lines = 0;     // number of lines read
  std::map<std::string, TirSection> sections;
  // "file:line: ..." notes: sections skipped, entries outside sections. The model builder
  // (magic_formula.hpp) appends the keys it does not support.
  std::vector<std::string> warnings;

  const TirEntry* find(const std::string& section, const std::string& key) const;
};

// Throws TireFileError with "file:line: " for a malformed entry (no '=', empty key or
// value, unterminated quote, unquoted value that is not a number in a numeric section, a
// duplicate key, a malformed section header).
TirFile parse_tir_text(const std::string& text, const std::string& name);
TirFile parse_tir(const std::string& path);

}  // namespace twin::tire
