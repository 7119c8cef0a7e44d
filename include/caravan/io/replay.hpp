#pragma once
/// The self-contained HTML replay of a run folder (issue 5): replay.html with the 3D scene, player
/// and plots, and the static Fig. 5 plot fig5.svg. Reads only the run folder's files.
#include <string>

namespace caravan {

/// Writes `<run_dir>/replay.html` and `<run_dir>/fig5.svg` from config.json, trajectory.csv,
/// mpc.csv and summary.json in `run_dir`. Returns an empty string on success, else the error.
std::string WriteReplay(const std::string& run_dir);

/// Whether this library has the 3D viewer compiled in (the bundle scripts/setup makes). Without it
/// (configured with -DCARAVAN_VIEWER=OFF) WriteReplay still writes replay.html with the run's data,
/// but the page shows no 3D scene and says so; $CARAVAN_REPLAY_TEMPLATE overrides either.
bool ReplayHasViewer();

}  // namespace caravan
