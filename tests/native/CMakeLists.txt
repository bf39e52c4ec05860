find_package(Catch2 2 REQUIRED)
include(Catch)

# Tests find the project's data through these paths: the shared motion capture (read-only;
# $SILK_SHARED_DATA at configure time, as for scripts/unpack-data, else ../shared/data beside
# the checkout) and the folder where scripts/unpack-data unpacks the Bandai Namco archives.
if(DEFINED ENV{SILK_SHARED_DATA} AND NOT "$ENV{SILK_SHARED_DATA}" STREQUAL "")
  get_filename_component(SILK_SHARED_DATA "$ENV{SILK_SHARED_DATA}" ABSOLUTE BASE_DIR ${CMAKE_SOURCE_DIR})
else()
  get_filename_component(SILK_SHARED_DATA ${CMAKE_SOURCE_DIR}/../shared/data ABSOLUTE)
endif()
set(SILK_UNPACKED_DATA ${CMAKE_SOURCE_DIR}/.data CACHE PATH "Unpacked data folder")

add_library(silk_catch_main OBJECT catch_main.cpp)
target_link_libraries(silk_catch_main PUBLIC Catch2::Catch2)

# Synthetic rigs with a known answer (synthetic_rig.hpp), for the tests of the mapping, the
# retargeting and SILK on any rig.
add_library(silk_synthetic_rig OBJECT synthetic_rig.cpp)
target_link_libraries(silk_synthetic_rig PUBLIC silk_core nlohmann_json::nlohmann_json)
target_compile_options(silk_synthetic_rig PRIVATE -Wall -Wextra -Werror)
set(SILK_SYNTHETIC_RIG_TESTS test_mapping test_retarget test_inbetween_any_rig test_edit)

# One executable per test file: a module's tests build and run on their own.
file(GLOB SILK_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src IN LISTS SILK_TEST_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} test_support.cpp $<TARGET_OBJECTS:silk_catch_main>)
  if(name IN_LIST SILK_SYNTHETIC_RIG_TESTS)
    target_sources(${name} PRIVATE $<TARGET_OBJECTS:silk_synthetic_rig>)
  endif()
  target_link_libraries(${name} PRIVATE silk_core nlohmann_json::nlohmann_json Catch2::Catch2)
  # The core's internal headers too (core/src), for the tests of its internal pieces.
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
  target_compile_options(${name} PRIVATE -Wall -Wextra -Werror)
  target_compile_definitions(${name} PRIVATE
    SILK_SHARED_DATA="${SILK_SHARED_DATA}"
    SILK_UNPACKED_DATA="${SILK_UNPACKED_DATA}"
    SILK_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data"
    SILK_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    SILK_CLI_PATH="$<TARGET_FILE:silk>")
  catch_discover_tests(${name} TEST_PREFIX "${name}: ")
endforeach()
