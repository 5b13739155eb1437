# patina_skyprobe: reading and validating an uploaded HDR latitude-longitude sky probe through
# OpenImageIO. The server checks a probe when it arrives (PUT /api/models/{id}/probes/{name});
# the bake worker's encodeSky reads the same files (bake-worker/src/sun/sky_probe.h projects them).
add_library(patina_skyprobe STATIC
  src/probe_image.cpp
)
target_include_directories(patina_skyprobe PUBLIC include)
target_link_libraries(patina_skyprobe PUBLIC patina_protocol)
patina_set_warnings(patina_skyprobe)
# Linked by library file: Debian's OpenImageIO::OpenImageIO target lists /usr/include/opencv4,
# which does not exist without OpenCV's headers, and CMake refuses such a target.
find_library(PATINA_OIIO_LIBRARY OpenImageIO REQUIRED)
find_library(PATINA_OIIO_UTIL_LIBRARY OpenImageIO_Util REQUIRED)
target_link_libraries(patina_skyprobe PRIVATE ${PATINA_OIIO_LIBRARY} ${PATINA_OIIO_UTIL_LIBRARY})
