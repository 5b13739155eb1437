# patina_protocol: the one source of truth for what crosses a process boundary.
add_library(patina_protocol STATIC
  src/status.cpp
  src/scene.cpp
  src/camera.cpp
  src/json_fields.cpp
  src/job_inputs.cpp
  src/stage_report.cpp
  src/model_index.cpp
  src/hotspot.cpp
  src/layout.cpp
  src/color_edit.cpp
  src/print_request.cpp
  src/model_export.cpp
  src/model_requests.cpp
  src/token_requests.cpp
  src/upload_requests.cpp
  src/ws_messages.cpp
)
target_include_directories(patina_protocol PUBLIC include)
target_link_libraries(patina_protocol PUBLIC nlohmann_json::nlohmann_json)
patina_set_warnings(patina_protocol)

# A scan uploaded as one ZIP (scan_archive.h): checked by the server when the upload ends,
# unpacked by the worker with the same rules. Its own library so only they link libzip.
add_library(patina_scan_archive STATIC src/scan_archive.cpp)
target_link_libraries(patina_scan_archive PUBLIC patina_protocol PRIVATE ${PATINA_LIBZIP_LIBRARY})
target_include_directories(patina_scan_archive PRIVATE ${PATINA_LIBZIP_INCLUDE_DIR})
patina_set_warnings(patina_scan_archive)
