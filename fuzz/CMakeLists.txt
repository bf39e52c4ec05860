# libFuzzer harnesses: one executable per fuzz_*.cpp (scripts/fuzz runs them). Clang only,
# in a build folder of its own: scripts/build fuzz configures it with CMAKE_CXX_COMPILER=clang++.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SILK_BUILD_FUZZ needs clang (libFuzzer): configure a separate build "
                      "folder with -DCMAKE_CXX_COMPILER=clang++ (scripts/build fuzz does)")
endif()

# The library under test carries the coverage instrumentation and the sanitizers too.
set(SILK_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
target_compile_options(silk_core PRIVATE -fsanitize=fuzzer-no-link ${SILK_FUZZ_SANITIZERS})

file(GLOB SILK_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src IN LISTS SILK_FUZZ_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE silk_core)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${SILK_FUZZ_SANITIZERS}
                         -Wall -Wextra -Wpedantic -Wshadow -Werror)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${SILK_FUZZ_SANITIZERS})
endforeach()
# fuzz_inbetween runs SILK, and fuzz_mapping retargets onto its skeleton, with the tiny parity
# fixture of this source tree (SILK_FUZZ_MODEL at run time names another).
foreach(harness fuzz_inbetween fuzz_mapping)
  target_compile_definitions(${harness} PRIVATE
                             SILK_FUZZ_TINY_MODEL="${PROJECT_SOURCE_DIR}/models/fixtures/tiny.safetensors")
endforeach()
