// .tir reader and Magic Formula model building: the real files parse, unsupported keys are
// listed, malformed copies fail with the file, line and key.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "twin/tire/magic_formula.hpp"
#include "twin/tire/tir_file.hpp"

namespace twin::tire {
namespace {

std::string data(const std::string& f) { return std::string(TWIN_SOURCE_DIR) + "/tests/data/tir/" + f; }

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// 1-based line number of the first line containing `needle`.
int line_of(const std::string& text, const std::string& needle) {
  const std::size_t at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << needle;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

bool any_contains(const std::vector<std::string>& v, const std::string& s) {
  return std::any_of(v.begin(), v.end(), [&](const std::string& w) { return w.find(s) != std::string::npos; });
}

TEST(TireTirFile, BothRealFilesParseAndBuild) {
  for (const char* f : {"mf_185_80R14.tir", "HMMWV_Pac02Tire.tir"}) {
    SCOPED_TRACE(f);
    const TirFile t = parse_tir(data(f));
    EXPECT_GT(t.lines, 200);
    EXPECT_TRUE(t.sections.count("LONGITUDINAL_COEFFICIENTS"));
    const MagicFormula m = make_magic_formula(t);
    EXPECT_EQ(m.version, MfVersion::mf52);
    EXPECT_GT(m[FNOMIN], 0.0);
    EXPECT_GT(m[UNLOADED_RADIUS], 0.3);
  }
  const MagicFormula a = load_magic_formula(data("mf_185_80R14.tir"));
  EXPECT_DOUBLE_EQ(a[FNOMIN], 3800.0);
  EXPECT_DOUBLE_EQ(a[PKX1], 19.733);
  EXPECT_DOUBLE_EQ(a[UNLOADED_RADIUS], 0.376);
  EXPECT_DOUBLE_EQ(a[QSY1], 0.01);
  EXPECT_DOUBLE_EQ(a[PKY4], 2.0);  // absent: default
  EXPECT_TRUE(std::count(a.defaulted.begin(), a.defaulted.end(), "PKY4"));
  // Skipped sections and unsupported keys are listed with their lines.
  EXPECT_TRUE(any_contains(a.warnings, "section [SHAPE] is not used"));
  EXPECT_TRUE(any_contains(a.warnings, "section [MDI_HEADER] is not used"));
  EXPECT_TRUE(any_contains(a.warnings, "PTX1 in [LONGITUDINAL_COEFFICIENTS] is not supported"));
  EXPECT_TRUE(any_contains(a.warnings, "QTZ1 in [ALIGNING_COEFFICIENTS] is not supported"));
  const MagicFormula h = load_magic_formula(data("HMMWV_Pac02Tire.tir"));  // CRLF
  EXPECT_DOUBLE_EQ(h[FNOMIN], 35000.0);
  EXPECT_DOUBLE_EQ(h[LFZO], 0.580904846);
  EXPECT_DOUBLE_EQ(h[INFLPRES], 800000.0);  // IP of [TIRE_CONDITIONS]
  EXPECT_TRUE(any_contains(h.warnings, "LSGKP in [SCALING_COEFFICIENTS] is not supported"));
  EXPECT_TRUE(any_contains(h.warnings, "QPZ1 in [ALIGNING_COEFFICIENTS] is not supported"));
  for (const auto& w : h.warnings) std::printf("[tir] %s\n", w.c_str());
}

void expect_error(const std::string& text, int line, const std::string& needle) {
  try {
    make_magic_formula(parse_tir_text(text, "bad.tir"));
    ADD_FAILURE() << "no error, expected: " << needle;
  } catch (const TireFileError& e) {
    std::printf("[tir] error: %s\n", e.what());
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("bad.tir:" + std::to_string(line) + ": ", 0), 0u) << e.what();
  }
}

TEST(TireTirFile, ANonNumericCoefficientNamesItsLine) {
  std::string t = slurp(data("mf_185_80R14.tir"));
  const std::string from = "PDX1                     = 1.09";
  const int line = line_of(t, from);
  t.replace(t.find(from), from.size(), "PDX1 = abc");
  expect_error(t, line, "PDX1 = abc: not a number");
}

TEST(TireTirFile, ATruncatedFileFailsAtTheCutOrNamesTheFirstMissingCoefficient) {
  const std::string full = slurp(data("mf_185_80R14.tir"));
  // Cut in the middle of an entry: the value is missing.
  const std::string key = "PKX1                     =";
  const std::size_t cut = full.find(key) + key.size();
  expect_error(full.substr(0, cut), line_of(full, key), "PKX1: missing value");
  // Cut at the end of a line inside [LATERAL_COEFFICIENTS]: PDY2 is required and missing.
  const std::size_t at = full.find("PDY2 ");
  const std::string head = full.substr(0, at);
  expect_error(head, 0, "required coefficient PDY2 missing: not in [LATERAL_COEFFICIENTS]");
  // CRLF file cut after its lateral section: the aligning section is missing.
  const std::string crlf = slurp(data("HMMWV_Pac02Tire.tir"));
  expect_error(crlf.substr(0, crlf.find("[ALIGNING_COEFFICIENTS]")), 0,
               "required coefficient QBZ1 missing: no section [ALIGNING_COEFFICIENTS]");
}

TEST(TireTirFile, AMissingLongitudinalSectionIsRefusedNamingACoefficient) {
  std::string t = slurp(data("mf_185_80R14.tir"));
  const std::size_t a = t.find("[LONGITUDINAL_COEFFICIENTS]");
  const std::size_t b = t.find("[OVERTURNING_COEFFICIENTS]");
  t.erase(a, t.rfind('\n', b) - a);  // the header and all its entries
  expect_error(t, 0, "required coefficient PCX1 missing: no section [LONGITUDINAL_COEFFICIENTS]");
}

TEST(TireTirFile, MalformedLinesAreErrorsWithTheirLineNumbers) {
  const std::string base = "[MODEL]\nFITTYP = 61\n[LATERAL_COEFFICIENTS]\n";
  auto parse_error = [](const std::string& text, int line, const std::string& needle) {
    try {
      parse_tir_text(text, "x.tir");
      ADD_FAILURE() << needle;
    } catch (const TireFileError& e) {
      EXPECT_EQ(e.line(), line) << e.what();
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  parse_error(base + "PCY1 1.3\n", 4, "expected KEY = VALUE");
  parse_error(base + "PCY1 = 1.3\nPCY1 = 1.4\n", 5, "PCY1: repeated in [LATERAL_COEFFICIENTS] (first at line 4)");
  parse_error(base + "PCY1 = 'abc\n", 4, "unterminated quote");
  parse_error(base + "PCY1 = 1.3x  $ comment\n", 4, "PCY1 = 1.3x: not a number");
  parse_error("[MODEL\n", 1, "malformed section header");
  parse_error(base + "= 3\n", 4, "missing key");
  // Comments, quotes and CRLF are fine; '$' inside quotes is text.
  const TirFile f = parse_tir_text("[MODEL]\r\nTYRESIDE = 'LEFT $ x' $ c\r\n! note\r\nFITTYP = 61\r\n", "y.tir");
  EXPECT_EQ(f.find("MODEL", "TYRESIDE")->text, "LEFT $ x");
  EXPECT_TRUE(f.find("MODEL", "TYRESIDE")->quoted);
  EXPECT_DOUBLE_EQ(f.find("MODEL", "FITTYP")->number, 61.0);
  EXPECT_EQ(f.find("MODEL", "FITTYP")->line, 4);
}

TEST(TireTirFile, UnsupportedFittypAndUnitsAreRefusedWithTheirLine) {
  std::string t = slurp(data("mf_185_80R14.tir"));
  std::string u = t;
  const std::string fmt = "PROPERTY_FILE_FORMAT     ='PAC2002'";
  u.replace(u.find(fmt), fmt.size(), "FITTYP = 5");
  expect_error(u, line_of(t, fmt), "FITTYP = 5: unsupported");
  u = t;
  const std::string len = "LENGTH                   ='meter'";
  u.replace(u.find(len), len.size(), "LENGTH = 'furlong'");
  expect_error(u, line_of(t, len), "LENGTH = 'furlong': unsupported unit");
}

TEST(TireTirFile, UnitsAreConvertedToSi) {
  std::string t = slurp(data("mf_185_80R14.tir"));
  auto sub = [&](const std::string& a, const std::string& b) { t.replace(t.find(a), a.size(), b); };
  sub("LENGTH                   ='meter'", "LENGTH = 'mm'");
  sub("FORCE                    ='newton'", "FORCE = 'kN'");
  sub("ANGLE                    ='radian'", "ANGLE = 'degree'");
  sub("UNLOADED_RADIUS          = 0.376", "UNLOADED_RADIUS = 376");
  sub("FNOMIN                   = 3800", "FNOMIN = 3.8");
  sub("VERTICAL_STIFFNESS       = 1.75e+005", "VERTICAL_STIFFNESS = 0.175");  // kN/mm
  sub("ALPMAX                   = 1.5708", "ALPMAX = 90");
  const MagicFormula m = make_magic_formula(parse_tir_text(t, "mm.tir"));
  EXPECT_NEAR(m[UNLOADED_RADIUS], 0.376, 1e-15);
  EXPECT_NEAR(m[FNOMIN], 3800.0, 1e-9);
  EXPECT_NEAR(m[VERTICAL_STIFFNESS], 1.75e5, 1e-6);
  EXPECT_NEAR(m[ALPMAX], M_PI / 2, 1e-15);
  EXPECT_NEAR(m[LONGVL], 16.7e-3, 1e-15);  // 16.7 mm/s: LONGVL follows LENGTH/TIME too
}

}  // namespace
}  // namespace twin::tire
