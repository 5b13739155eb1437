// Layouts: how a museum configures the viewer for one model (GET/PUT /api/models/{id}/layout;
// issue 15 item 4). Every member is optional; an absent one leaves the viewer's default.
//
//   {"version": 1,
//    "title": "Minerva of Arezzo",            // at most 200 bytes
//    "credit": "Scan: ISTI-CNR, 2003",        // at most 2000 bytes
//    "background": "#202020",                 // "#rrggbb"
//    "controls": {"miniView": true, "light": true, "stats": false, "displayMenu": true,
//                 "timeSlider": true, "tools": true, "hotspotList": true},
//    "camera": {"target": [x, y, z], "distance": 2.5,      // the trackball's initial view
//               "orientation": [x, y, z, w], "fov": 45},   // unit quaternion; degrees in [1, 179]
//    "light": {"direction": [x, y, z], "exposure": 1.0},   // view space, not zero; [0.05, 20]
//    "compare": {"left": {"model": 1, "version": 2}, "right": {"model": 1, "version": 3},
//                "mode": "sideBySide" | "swipe",
//                "link": {"camera": true, "light": true, "section": true, "time": true,
//                         "display": true}},
//    "kiosk": {"enabled": true, "idleResetSeconds": 120},  // [5, 86400]
//    "panels": [{"id": "main", "kind": "viewer" | "text" | "image" | "hotspots" | "models",
//                "title": "…", "model": 1, "x": 0, "y": 0, "w": 1, "h": 1,  // fractions [0, 1]
//                "text": "…", "src": "https://…"}],                         // at most 64
//    "sync": [["main", "side"]],               // groups of panel ids whose cameras move together
//    "buttons": [{"label": "Reset", "action": "resetView" | "toggleHotspots" | "toggleLight" |
//                 "toggleAttribute" | "link", "target": "…", "panel": "main"}]}  // at most 64
//
// toJson writes `version` always and every other member only when present, so a document the
// server accepted reads back equal to what was sent. Messages name the JSON path:
// "layout.panels[2].kind: must be one of hotspots, image, models, text, viewer".
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/status.h"

namespace patina::protocol {

inline constexpr int kLayoutVersion = 1;

// Which of the viewer's controls show; absent members keep the viewer's default (shown).
struct LayoutControls {
  std::optional<bool> mini_view;     // "miniView"
  std::optional<bool> light;         // the light trackball
  std::optional<bool> stats;         // the statistics overlay
  std::optional<bool> display_menu;  // "displayMenu": the display modes (attributes, effects)
  std::optional<bool> time_slider;   // "timeSlider"
  std::optional<bool> tools;         // error px, hot-spot placing, projection, section, measure, print
  std::optional<bool> hotspot_list;  // "hotspotList": the list panel of the model's hot spots
};

// The trackball's initial view (web-client/src/ui/Trackball.js): the camera looks at `target`
// from `distance` along the direction `orientation` turns +z into.
struct LayoutCamera {
  std::array<double, 3> target{0, 0, 0};
  double distance = 1;                            // > 0
  std::array<double, 4> orientation{0, 0, 0, 1};  // x, y, z, w; unit length (within 1e-6), normalised
  std::optional<double> fov_degrees;              // "fov": vertical, [1, 179]
};

struct LayoutLight {
  std::array<double, 3> direction{0, 0, 1};  // view space, normalised
  std::optional<double> exposure;            // [0.05, 20]
};

// One side of a compare pairing: a model and, optionally, a version (else the current one).
struct CompareSide {
  std::int64_t model = 0;
  std::optional<std::int64_t> version;
};

enum class CompareMode { kSideBySide, kSwipe };
const char* compareModeName(CompareMode mode);

// What moves together between the two sides; absent members are linked.
struct CompareLinks {
  std::optional<bool> camera;
  std::optional<bool> light;
  std::optional<bool> section;
  std::optional<bool> time;
  std::optional<bool> display;
};

struct LayoutCompare {
  CompareSide left;
  CompareSide right;
  std::optional<CompareMode> mode;  // default side by side
  std::optional<CompareLinks> link;
};

// Kiosk mode: no chrome; after `idle_reset_seconds` without input the viewer returns to the
// initial view.
struct LayoutKiosk {
  bool enabled = false;
  std::optional<int> idle_reset_seconds;  // "idleResetSeconds": [5, 86400]
};

enum class PanelKind { kViewer, kText, kImage, kHotspots, kModels };
const char* panelKindName(PanelKind kind);

struct LayoutPanel {
  std::string id;  // a safe name (letters, digits, '.', '-', '_'), unique in the layout
  PanelKind kind = PanelKind::kViewer;
  std::optional<std::string> title;   // at most 20000 bytes
  std::optional<std::int64_t> model;  // a model id (viewer panels)
  std::optional<double> x, y, w, h;   // fractions of the page, [0, 1]
  std::optional<std::string> text;    // at most 20000 bytes
  std::optional<std::string> src;     // an http(s) URL (image panels)
};

enum class ButtonAction { kResetView, kToggleHotspots, kToggleLight, kToggleAttribute, kLink };
const char* buttonActionName(ButtonAction action);

struct LayoutButton {
  std::string label;  // 1 to 200 bytes
  ButtonAction action = ButtonAction::kResetView;
  std::optional<std::string> target;  // an http(s) URL for link (required); any string otherwise
  std::optional<std::string> panel;   // the id of a panel of the layout
};

struct Layout {
  int version = kLayoutVersion;
  std::optional<std::string> title;
  std::optional<std::string> credit;
  std::optional<std::string> background;
  std::optional<LayoutControls> controls;
  std::optional<LayoutCamera> camera;
  std::optional<LayoutLight> light;
  std::optional<LayoutCompare> compare;
  std::optional<LayoutKiosk> kiosk;
  std::optional<std::vector<LayoutPanel>> panels;
  std::optional<std::vector<std::vector<std::string>>> sync;
  std::optional<std::vector<LayoutButton>> buttons;

  nlohmann::json toJson() const;
  std::string toJsonText() const;
  static StatusOr<Layout> fromJson(const nlohmann::json& document);
};

}  // namespace patina::protocol
