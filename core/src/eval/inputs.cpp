// Readers for the evaluation's side inputs: KITTI stamp files and challenge-interval CSVs.
#include <tether/engine/eval.hpp>

#include "../sdk/text_file.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace tether {
namespace {

using detail::DataLines;

std::string trim(const std::string& text) {
  const std::size_t begin = text.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return {};
  const std::size_t end = text.find_last_not_of(" \t\r\n");
  return text.substr(begin, end - begin + 1);
}

// A whole token as a finite double.
bool parse_double(const std::string& token, double* value) {
  const std::string t = trim(token);
  if (t.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *value = v;
  return true;
}

}  // namespace

Result<std::vector<double>> read_stamps(const std::string& path) {
  DataLines lines;
  if (Status s = lines.open(path); !s) return s;
  std::vector<double> stamps;
  while (lines.next()) {
    const std::string t = trim(lines.line());
    double stamp = 0.0;
    if (!parse_double(t, &stamp)) return lines.error("expected one stamp [s], got '" + t + "'");
    stamps.push_back(stamp);
  }
  if (Status s = lines.finish(); !s) return s;
  return stamps;
}

Result<std::vector<ChallengeInterval>> read_challenge_intervals(const std::string& path) {
  DataLines lines;
  if (Status s = lines.open(path); !s) return s;
  std::vector<ChallengeInterval> intervals;
  while (lines.next()) {
    const std::string t = trim(lines.line());
    const std::size_t c1 = t.find(',');
    const std::size_t c2 = c1 == std::string::npos ? std::string::npos : t.find(',', c1 + 1);
    if (c2 == std::string::npos) return lines.error("expected start_s,end_s,label");
    ChallengeInterval interval;
    if (!parse_double(t.substr(0, c1), &interval.start_s)) {
      return lines.error("start_s is not a number: '" + trim(t.substr(0, c1)) + "'");
    }
    if (!parse_double(t.substr(c1 + 1, c2 - c1 - 1), &interval.end_s)) {
      return lines.error("end_s is not a number: '" + trim(t.substr(c1 + 1, c2 - c1 - 1)) + "'");
    }
    if (interval.end_s < interval.start_s) return lines.error("end_s is before start_s");
    interval.label = trim(t.substr(c2 + 1));
    intervals.push_back(std::move(interval));
  }
  if (Status s = lines.finish(); !s) return s;
  return intervals;
}

}  // namespace tether
