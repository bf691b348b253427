#include <tether/status.hpp>

namespace tether {

const char* to_string(Status::Code code) {
  switch (code) {
    case Status::Code::kOk: return "ok";
    case Status::Code::kInvalidArgument: return "invalid argument";
    case Status::Code::kNotFound: return "not found";
    case Status::Code::kIoError: return "i/o error";
    case Status::Code::kParseError: return "parse error";
    case Status::Code::kUnsupported: return "unsupported";
    case Status::Code::kInsufficientData: return "insufficient data";
    case Status::Code::kDegenerate: return "degenerate";
    case Status::Code::kEndOfStream: return "end of stream";
    case Status::Code::kAbiMismatch: return "ABI mismatch";
    case Status::Code::kInternal: return "internal error";
  }
  return "unknown";
}

std::string Status::to_string() const {
  if (is_ok()) return "ok";
  return std::string(tether::to_string(code_)) + ": " + message_;
}

}  // namespace tether
