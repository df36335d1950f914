// Which vins-drt produced an output: the release version and the source commit of the build.
#pragma once

namespace vins::app {

/// The project's version (CMake's PROJECT_VERSION), e.g. "0.1.0".
const char* version();

/// The git commit the binary was built from (12 hex digits), with "-modified" when tracked
/// files differed from it at build time (untracked files do not count) and "-unknown-state"
/// when git could not say; "unknown" when the source folder is not the top of a git checkout.
const char* source_commit();

}  // namespace vins::app
