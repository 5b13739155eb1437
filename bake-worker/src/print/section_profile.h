// A section's profile (issue 14 item 2): the intersection of a plane with the full-resolution
// surface as chained polylines in model units on the plane, written as SVG so an architect can
// place it in CAD at 1:1. Segments are chained through the points where they cross triangle
// edges, keyed by the edge's two end positions (a print surface repeats border vertices once per
// patch, bit-identically), so a closed cross-section comes out as closed loops and a hole in the
// scan as open polylines with their ends where the scan ends — nothing is invented to close them.
// A vertex exactly on the plane counts as on the positive side (symbolic perturbation), so every
// crossing triangle gives exactly one segment.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "patina/protocol/print_request.h"
#include "print/print_surface.h"

namespace patina::bake {

// Coordinates on the plane: p = point + x * axis_x + y * axis_y (model units, the surface frame).
struct PlaneBasis {
  std::array<double, 3> point{0, 0, 0}, axis_x{1, 0, 0}, axis_y{0, 1, 0};
};

struct Polyline {
  std::vector<std::array<double, 2>> points;  // plane coordinates
  bool closed = false;                        // the last point joins the first (not repeated)
};

// The basis a section's SVG uses: seen from the removed side (looking along -normal), x to the
// right and y up, y being `up` made orthogonal to the normal (or, when `up` is within ~8 degrees
// of the normal, the first of +y, +z that is not).
PlaneBasis sectionBasis(const protocol::SectionPlane& plane, const std::array<double, 3>& up);

// The plane's profile through `surface`, chained. Loops first, then open polylines, each in the
// order found; degenerate (single-point) pieces are dropped.
std::vector<Polyline> sectionProfile(const PrintSurface& surface, const PlaneBasis& basis,
                                     const std::array<double, 3>& normal);

// The SVG document: viewBox in model units on the plane (y flipped to SVG's downward axis, so it
// reads as seen), width/height in mm (model units x mm_per_unit) so 1:1 prints at true size;
// closed loops as <polygon>, open pieces as <polyline>; a comment names the plane and the basis.
std::string profileSvg(const std::vector<Polyline>& profile, const PlaneBasis& basis,
                       const std::array<double, 3>& normal, const std::string& units, double mm_per_unit);

}  // namespace patina::bake
