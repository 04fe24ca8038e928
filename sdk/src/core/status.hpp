// Status: a result code (the C API's comocap_result values) with a message, used by every layer.
#pragma once

#include <string>
#include <utility>

#include "comocap/comocap.h"

namespace comocap {

class Status {
 public:
  Status() = default;
  Status(comocap_result code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status ok() { return Status(); }

  bool is_ok() const { return code_ >= 0; }
  explicit operator bool() const { return is_ok(); }
  comocap_result code() const { return code_; }
  const std::string& message() const { return message_; }

 private:
  comocap_result code_ = COMOCAP_SUCCESS;
  std::string message_;
};

#define COMOCAP_RETURN_IF_ERROR(expr)        \
  do {                                       \
    ::comocap::Status status_ = (expr);      \
    if (!status_.is_ok()) return status_;    \
  } while (0)

}  // namespace comocap
