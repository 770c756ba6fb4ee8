#pragma once
// Scaffolding shared by the unit tests: scratch folders and whole-file reads. Only the
// standard library and GoogleTest, so every unit test binary can use it.
#include <gtest/gtest.h>
#include <stdlib.h>  // mkdtemp

#include <cctype>
#include <cerrno>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace twin::test {

namespace fs = std::filesystem;

// "twin_<suite>_<test>_" for the running test (parameterised names made file-safe), or
// "twin_test_" outside a test.
inline std::string current_test_prefix() {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  if (info == nullptr) return "twin_test_";
  std::string name = std::string("twin_") + info->test_suite_name() + "_" + info->name() + "_";
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return name;
}

// A new, empty folder under `base` (made by mkdtemp, its name starting with `prefix`),
// removed with everything in it when this goes.
struct TempDir {
  fs::path path;

  explicit TempDir(const std::string& prefix = current_test_prefix(), const fs::path& base = fs::temp_directory_path()) {
    std::string tmpl = (base / (prefix + "XXXXXX")).string();
    if (::mkdtemp(tmpl.data()) == nullptr) {
      throw std::system_error(errno, std::generic_category(), "mkdtemp " + tmpl);
    }
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  // Writes `text` to path / name (making the folders on the way) and returns that path.
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = path / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
};

// Every byte of the file at `path`, as Byte (char, std::uint8_t, ...).
template <class Byte = char>
std::vector<Byte> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Expects fn() to throw std::invalid_argument whose message contains every fragment.
template <class F>
void expect_refusal(F&& fn, std::initializer_list<std::string> fragments) {
  try {
    fn();
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    for (const auto& f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << msg;
  }
}

}  // namespace twin::test
