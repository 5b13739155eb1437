# Warnings, set once for every Patina target (after meshoptimizer's CMakeLists.txt).
add_library(patina_warnings INTERFACE)
target_compile_options(patina_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wnon-virtual-dtor -Wcast-align -Wunused
  -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough
  $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
  $<$<CXX_COMPILER_ID:Clang>:-Wshadow-uncaptured-local -Wno-gnu-zero-variadic-macro-arguments -Wno-nullability-extension>)

# patina_set_warnings(target): attach the warning set to a target of ours.
function(patina_set_warnings target)
  target_link_libraries(${target} PRIVATE patina_warnings)
endfunction()
