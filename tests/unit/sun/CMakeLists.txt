# Sun and sky (thesis ch. 5): solar position vs the BAKE-NOTES vectors, the day schedule, the
# sun-shadow masks against closed forms, SH projection of analytic skies, the stages in runBake.
patina_add_gtest(NAME sun_test
  SOURCES solar_position_test.cpp sky_model_test.cpp sun_shadows_test.cpp sun_sky_stages_test.cpp
    sun_radiance_test.cpp
  LIBS patina_bake_lib patina_catalog draco::draco
  LABELS sun
  TIMEOUT 120)
