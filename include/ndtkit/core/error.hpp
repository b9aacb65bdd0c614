// SPDX-License-Identifier: BSD-3-Clause
// Typed exceptions thrown at the API edge. Library code never prints or exits.
#pragma once

#include <stdexcept>
#include <string>

namespace ndtkit {

/// Base of every ndtkit error.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file could not be opened, read or written.
class IoError : public Error {
 public:
  using Error::Error;
};

/// A file was read but its content is malformed (truncated, wrong counts, bad header, checksum).
class FormatError : public Error {
 public:
  using Error::Error;
};

/// A configuration key or value is invalid; the message names the key.
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// An argument violates a documented precondition.
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

}  // namespace ndtkit
