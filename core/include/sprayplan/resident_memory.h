#pragma once
// Resident memory of this process, for the per-phase figures of report.json and the benches
// (issue 11: the memory of every phase must grow linearly with the surface area).

namespace sprayplan {

/// The largest resident set since the process started, in MiB (Linux VmHWM); 0 where the system
/// does not say. It is never reset here: clearing it (/proc/self/clear_refs) would also hide the
/// process's peak from getrusage and /usr/bin/time.
double peak_resident_mib();

}  // namespace sprayplan
