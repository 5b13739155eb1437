// A temple front for the site (sun and sky) tests and e2e (issue 18): a stepped platform, a row
// of columns before a cella wall, an entablature and a pediment, +z up, metres, the front facing
// -y (south when north is +y). Every part is a closed, outward-wound solid (no boundary edges);
// the columns are sunk 5 cm into the platform and the entablature so no faces coincide.
// Extent: x [-14, 14], y [-8, 8], z [0, 13.6]. A PLY reads as +y up by default: bake it with
// the scene's "up": "+z" (the sun's model frame is +z up either way). The request sets the columns' facets and rings:
// 68 triangles of boxes and prism plus 8 columns of 2 s (k + 1) triangles (s >= 8 facets,
// k >= 1 rings), within 2 % of the request from 1000 triangles on, at least 324.
#pragma once

#include "generate/generate.h"

namespace patina::bake {

Mesh makeTemple(const GenerateOptions& options);

}  // namespace patina::bake
