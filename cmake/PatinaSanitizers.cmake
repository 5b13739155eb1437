# PATINA_SANITIZE=ON builds every target with ASan + UBSan (the test suite runs under it).
if(PATINA_SANITIZE)
  set(_patina_san -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_compile_options(${_patina_san})
  add_link_options(${_patina_san})
endif()

# Flags for libFuzzer targets: the fuzzer runtime plus ASan + UBSan, whatever PATINA_SANITIZE says.
set(PATINA_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
