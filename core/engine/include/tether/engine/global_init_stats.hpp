// How the global initialization went (a start without init.pose): the session counts it, and a
// run's summary reports it.
#pragma once

#include <cstddef>

namespace tether {

struct GlobalInitStats {
  std::size_t attempts = 0;
  bool verified = false;
  double stamp = 0.0;                                         ///< [s] data time of the frame tracking started from
  double compute_ms = 0.0;                                    ///< gravity + search + refinement of every attempt, summed
  double gravity_ms = 0.0, search_ms = 0.0, refine_ms = 0.0;  ///< of the attempt that verified
};

}  // namespace tether
