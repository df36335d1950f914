// What the CPU the process runs on can do, for the frontend kernels that also have an AVX2
// build (CLAHE blend, LK search); each falls back to its portable build otherwise.
#pragma once

namespace vins::frontend {

/// Whether the CPU runs AVX2 code (false where the compiler cannot target it).
bool cpu_has_avx2();

}  // namespace vins::frontend
