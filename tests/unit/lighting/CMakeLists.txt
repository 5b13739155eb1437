# Lighting bakes (issue 7): RayScene, the AO/obscurance/bounce/SH kernels, attribute encodings,
# the stages over a real DAG and inside runBake.
patina_add_gtest(NAME lighting_test
  SOURCES ray_scene_test.cpp occlusion_transfer_test.cpp attribute_encoding_test.cpp
          lighting_stages_test.cpp lighting_pipeline_test.cpp
  LIBS patina_bake_lib patina_catalog draco::draco
  LABELS lighting
  TIMEOUT 120)

# Bakes by blocks (issue 20): blocked AO / SH / sun against the single BVH on igea and a relief.
patina_add_gtest(NAME lighting_blocks_test
  SOURCES block_tracing_test.cpp
  LIBS patina_bake_lib draco::draco
  LABELS lighting
  TIMEOUT 300)
