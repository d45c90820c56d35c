#pragma once

namespace onral {
/// The code version (git describe at configure time) recorded in every artefact's provenance.
const char* CodeVersion();
}  // namespace onral
