#pragma once
/// @file text_file.hpp
/// Test helpers for deriving a bad robot file from a good one: read a whole text file, replace
/// the first occurrence of a line fragment. Every command loads the whole robot file, so a test of
/// one defect starts from a preset and changes exactly that (nothing else may be broken).

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

namespace wheelleg::testing {

/// The whole file ("" if it cannot be opened: the caller's expectations then fail).
inline std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// `text` with its first `from` replaced by `to`; a missing `from` is a test failure.
inline std::string ReplaceFirst(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "not in the text: " << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

}  // namespace wheelleg::testing
