#pragma once
// Errors raised by the grid module and the loaders built on it.
#include <filesystem>
#include <stdexcept>
#include <string>

namespace scanmesh {

/// Base of every error scanmesh throws on purpose; what() is a one-line message an operator can act on.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file could not be read, parsed or written. what() names the file and the problem.
class FileError : public Error {
 public:
  FileError(const std::filesystem::path& path, const std::string& problem)
      : Error(path.string() + ": " + problem), path_(path), problem_(problem) {}
  const std::filesystem::path& path() const noexcept { return path_; }
  const std::string& problem() const noexcept { return problem_; }

 private:
  std::filesystem::path path_;
  std::string problem_;
};

/// A function was called with arguments outside its documented contract.
class ArgumentError : public Error {
 public:
  using Error::Error;
};

}  // namespace scanmesh
