# patina_web: bundles the web client (npm run build -> web-client/dist), served by patina-server.
if(PATINA_BUILD_WEB AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/package.json)
  find_program(NPM npm REQUIRED)
  file(GLOB_RECURSE patina_web_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
  file(GLOB patina_web_pages CONFIGURE_DEPENDS
    ${CMAKE_CURRENT_SOURCE_DIR}/*.html ${CMAKE_CURRENT_SOURCE_DIR}/public/*
    ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
    ${CMAKE_CURRENT_SOURCE_DIR}/vite.config.*)
  add_custom_command(
    OUTPUT ${CMAKE_CURRENT_SOURCE_DIR}/dist/index.html
    COMMAND ${NPM} run --silent build
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    DEPENDS ${patina_web_sources} ${patina_web_pages}
    COMMENT "Bundling the web client")
  add_custom_target(patina_web ALL DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dist/index.html)
endif()
