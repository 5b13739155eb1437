# Lighting bakes (issue 7): RayScene, the AO/obscurance/bounce/SH kernels, attribute encodings.
patina_add_gtest(NAME lighting_test
  SOURCES ray_scene_test.cpp occlusion_transfer_test.cpp attribute_encoding_test.cpp
          lighting_stages_test.cpp
  LIBS patina_bake_lib
  LABELS lighting
  TIMEOUT 120)
