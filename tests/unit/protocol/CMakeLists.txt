# Unit tests of patina_protocol: Status, the scene document, camera registrations, job inputs,
# stage reports (the colour report), the model index, the model-file format, hot spots and layouts,
# the model and upload routes' request bodies and the WebSocket messages.
patina_add_gtest(NAME protocol_unit_tests
  SOURCES status_test.cpp scene_test.cpp camera_test.cpp job_inputs_test.cpp stage_report_test.cpp
          model_index_test.cpp hotspot_test.cpp layout_test.cpp print_request_test.cpp
          model_requests_test.cpp upload_requests_test.cpp ws_messages_test.cpp
  LIBS patina_protocol
  LABELS protocol)

# The golden vectors of tests/golden/ (the C++ half; tests/web/golden_vectors.test.js is the other):
# the encoder must reproduce them byte for byte.
patina_add_gtest(NAME golden_vectors_test
  SOURCES golden_vectors_test.cpp
  LIBS patina_bake_lib patina_protocol
  LABELS protocol golden)
