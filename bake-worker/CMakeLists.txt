# patina_bake_lib: the bake pipeline (stages over shared state); patina-bake: its thin CLI.
# Sources are listed per area; keep each list explicit.
set(patina_bake_sources
  # --- cli (subcommands of patina-bake) ---
  src/cli.cpp
  # --- mesh + ingest (parsers, validation, generator) ---
  src/cli_ingest.cpp
  src/cli_generate.cpp
  src/cli_generate_photos.cpp
  src/mesh/mesh_edges.cpp
  src/ingest/ply_reader.cpp
  src/ingest/obj_reader.cpp
  src/ingest/stl_reader.cpp
  src/ingest/gltf_reader.cpp
  src/ingest/ingest.cpp
  src/ingest/streamed_ply.cpp
  src/generate/generate.cpp
  src/generate/calibration.cpp
  src/generate/temple.cpp
  # --- pipeline (stage planning from the scene) ---
  src/parallel_for.cpp
  src/pipeline.cpp
  src/bake_cache.cpp
  src/cli_bake.cpp
  src/stages/ingest.cpp
  src/stages/build_hierarchy.cpp
  src/stages/encode_patches.cpp
  src/stages/publish.cpp
  # --- hierarchy (buildHierarchy, encodePatches, publish) ---
  src/hierarchy/hierarchy.cpp
  src/hierarchy/cell_spill.cpp
  src/hierarchy/node_store.cpp
  src/hierarchy/patch_encoder.cpp
  src/hierarchy/model_writer.cpp
  src/hierarchy/triangle_distance.cpp
  # --- lighting (bakeAmbientOcclusion, bakeShOcclusion) ---
  src/raycast/embree_scene.cpp
  src/raycast/ray_scene.cpp
  src/lighting/hemisphere_sampling.cpp
  src/lighting/spherical_harmonics.cpp
  src/lighting/occlusion_transfer.cpp
  src/lighting/attribute_encoding.cpp
  src/lighting/dag_vertices.cpp
  src/lighting/block_tracing.cpp
  src/raycast/shared_ray_scene.cpp
  src/stages/bake_ambient_occlusion.cpp
  src/stages/bake_sh_occlusion.cpp
  # sun and sky (bakeSunShadows, encodeSky; thesis ch. 5)
  src/sun/solar_position.cpp
  src/sun/sun_schedule.cpp
  src/sun/sun_shadows.cpp
  src/sun/sky_model.cpp
  src/sun/sun_radiance.cpp
  src/sun/sky_probe.cpp
  src/stages/bake_sun_shadows.cpp
  src/stages/encode_sky.cpp
  # --- colour (bakeColor: photo colour mapping) ---
  src/color/color_space.cpp
  src/color/scan_color.cpp
  src/color/scan_color_levels.cpp
  src/color/photo_image.cpp
  src/color/view_maps.cpp
  src/color/color_mapping.cpp
  src/color/packed_view_store.cpp
  src/color/synthetic_photos.cpp
  src/color/camera_files.cpp
  src/color/color_correction.cpp
  src/color/harmonization.cpp
  src/stages/bake_color.cpp
  # --- inspection (bakeDeviation: deviation maps) ---
  src/stages/bake_deviation.cpp
  # --- inspection (technical prints: orthographic TIFF, sections, SVG profiles; issue 14) ---
  src/print/print_surface.cpp
  src/print/ortho_scene.cpp
  src/print/section_profile.cpp
  src/print/srgb_byte.cpp
  src/print/print_renderer.cpp
  src/print/thumbnail.cpp
  src/cli_print.cpp
  # --- exports (GLB of a cut, 3D Tiles 1.1 of the DAG; issue 16) ---
  src/export/cut_mesh.cpp
  src/export/glb_writer.cpp
  src/export/glb_export.cpp
  src/export/tileset_writer.cpp
  src/cli_export.cpp
  # --- worker (job loop) ---
  src/worker/job_heartbeat.cpp
  src/worker/job_runner.cpp
  src/worker/print_job_runner.cpp
  src/worker/export_job_runner.cpp
  src/cli_worker.cpp
)
add_library(patina_bake_lib STATIC ${patina_bake_sources})
target_include_directories(patina_bake_lib PUBLIC src)
target_link_libraries(patina_bake_lib
  PUBLIC patina_protocol patina_scan_archive patina_catalog patina_blobstore patina_skyprobe
  PRIVATE draco::draco OpenMeshCore embree meshoptimizer::meshoptimizer
          SQLite::SQLite3 OpenSSL::Crypto Threads::Threads)
patina_set_warnings(patina_bake_lib)
# colour: photos are decoded and written through OpenImageIO (only src/color/photo_image.cpp).
# Linked by library file: Debian's OpenImageIO::OpenImageIO target lists /usr/include/opencv4,
# which does not exist without OpenCV's headers, and CMake refuses such a target.
find_library(PATINA_OIIO_LIBRARY OpenImageIO REQUIRED)
find_library(PATINA_OIIO_UTIL_LIBRARY OpenImageIO_Util REQUIRED)
target_link_libraries(patina_bake_lib PRIVATE ${PATINA_OIIO_LIBRARY} ${PATINA_OIIO_UTIL_LIBRARY})

add_executable(patina-bake src/main.cpp)
target_link_libraries(patina-bake PRIVATE patina_bake_lib)
patina_set_warnings(patina-bake)
# The Patina version an export names in its provenance (asset.extras.patina.patinaVersion).
set_source_files_properties(src/export/glb_export.cpp PROPERTIES COMPILE_DEFINITIONS "PATINA_VERSION=\"${PROJECT_VERSION}\"")
# The print's shading has a scalar path and an SSE path that must give the same floats: no fused
# multiply-adds in either (baseline x86-64 has none; this keeps an -march=... build the same).
set_source_files_properties(src/print/print_renderer.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
