// What the session logs of global-localization attempts (the global start and re-localization).
// Internal to core/src/engine; not installed.
#pragma once

#include <tether/engine/estimator/global_init.hpp>

#include <cstddef>

namespace tether {

/// Every refined hypothesis of the attempt, at debug level.
void log_hypotheses(const GlobalInitAttempt& a);

/// The verified global start: the pose, the fit, the time spent, and the map's gravity direction
/// against the window's (a warning when the map does not look gravity-aligned).
void log_global_start(const GlobalInitAttempt& a, std::size_t attempts, const InitialState& state);

}  // namespace tether
