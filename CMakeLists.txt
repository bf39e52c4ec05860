cmake_minimum_required(VERSION 3.16)
project(silk_web VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(SILK_BUILD_TESTS "Build the Catch2 test suite" ON)
option(SILK_BUILD_CLI "Build the silk command-line tool" ON)
option(SILK_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SILK_BUILD_FUZZ "Build the libFuzzer harnesses under fuzz/ (clang only, own build folder)" OFF)

# Native builds are optimised for the CPU they are built on, as llama.cpp does: the network's
# matrix products run about 3x faster with AVX2/FMA than with x86-64's baseline SSE2. Turn it
# off to build binaries that run on other machines.
option(SILK_NATIVE_ARCH "Optimise native builds for this CPU (-march=native)" ON)
if(SILK_NATIVE_ARCH AND NOT EMSCRIPTEN)
  add_compile_options(-march=native)
endif()

if(SILK_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

if(EMSCRIPTEN)
  # The WebAssembly build (scripts/build wasm): the core and the wasm module, nothing else.
  # GLM and nlohmann/json are the same header-only Debian packages as natively.
  include(wasm/dependencies.cmake)
else()
  find_package(glm REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
endif()

# Skeleton profiles are data (core/profiles/*.json); they are compiled into the library so
# the native tools and the WebAssembly module carry the same ones without a file system.
file(GLOB SILK_PROFILE_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/profiles/*.json)
set(SILK_PROFILES_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/profiles_data.cpp)
add_custom_command(
  OUTPUT ${SILK_PROFILES_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${SILK_PROFILES_CPP} "-DINPUTS=${SILK_PROFILE_FILES}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/core/embed_profiles.cmake
  DEPENDS ${SILK_PROFILE_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/core/embed_profiles.cmake
  COMMENT "Embedding skeleton profiles" VERBATIM)

file(GLOB SILK_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/src/*.cpp)
add_library(silk_core STATIC ${SILK_CORE_SOURCES} ${SILK_PROFILES_CPP})
target_include_directories(silk_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core/include)
# GLM is in the public headers; nlohmann/json only inside the core's sources (the model file,
# the profiles, the mapping file, the benchmark's JSON), so it stays out of users' builds.
target_link_libraries(silk_core PUBLIC glm::glm PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(silk_core PUBLIC GLM_FORCE_CTOR_INIT GLM_ENABLE_EXPERIMENTAL)
# More than one thread for the network's matrix products (Transformer::set_threads) comes from
# the OpenMP loop over column panels in core/src/gemm.cpp; without OpenMP it runs on one thread.
if(NOT EMSCRIPTEN)
  find_package(OpenMP)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(silk_core PUBLIC OpenMP::OpenMP_CXX)
  endif()
endif()
# No errno from the maths (nothing reads it), so that loops of square roots vectorise.
target_compile_options(silk_core PRIVATE -fno-math-errno -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror)
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  # Loops marked as free of overlaps (SILK_INDEPENDENT_ITERATIONS) that a build cannot vectorise
  # (the fuzzers' instrumented one) are only slower, not wrong.
  target_compile_options(silk_core PRIVATE -Wno-pass-failed)
endif()
set_target_properties(silk_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# FK of a whole window runs vectorised, of one frame (an edit) one joint at a time; without
# fused multiply-adds both round each product and sum alike, so the two agree bit for bit.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/core/src/kinematics.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

if(EMSCRIPTEN)
  add_subdirectory(wasm)
  return()
endif()

if(SILK_BUILD_CLI)
  file(GLOB SILK_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/tools/*.cpp)
  add_executable(silk ${SILK_CLI_SOURCES})
  target_link_libraries(silk PRIVATE silk_core nlohmann_json::nlohmann_json)
  target_compile_definitions(silk PRIVATE SILK_DEFAULT_MODEL="${CMAKE_CURRENT_SOURCE_DIR}/models/silk-small-bandai.safetensors")
  target_compile_options(silk PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Werror)
endif()

# The Python extension `silk_core` (training only: the trainer reaches the core's features
# through it). Built against Debian's interpreter, the one python3-torch is installed for,
# unless Python3_EXECUTABLE says otherwise. Never under the sanitizers: an instrumented module
# cannot be loaded into an uninstrumented interpreter.
set(SILK_PYTHON_DEFAULT OFF)
if(NOT SILK_SANITIZE)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development QUIET)
  find_package(pybind11 CONFIG QUIET)
  if(Python3_FOUND AND pybind11_FOUND)
    set(SILK_PYTHON_DEFAULT ON)
  endif()
endif()
option(SILK_BUILD_PYTHON "Build the silk_core Python extension into <build>/python" ${SILK_PYTHON_DEFAULT})
if(SILK_BUILD_PYTHON)
  if(SILK_SANITIZE)
    message(FATAL_ERROR "SILK_BUILD_PYTHON cannot be combined with SILK_SANITIZE")
  endif()
  find_package(Python3 COMPONENTS Interpreter Development REQUIRED)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(silk_core_py MODULE NO_EXTRAS python/silk_core.cpp)
  target_link_libraries(silk_core_py PRIVATE silk_core)
  target_include_directories(silk_core_py PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/core/src)  # common.hpp
  target_compile_options(silk_core_py PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror)
  set_target_properties(silk_core_py PROPERTIES OUTPUT_NAME silk_core
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
endif()

if(SILK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/native)
endif()

option(SILK_BUILD_BENCH "Build the speed benchmarks under bench/" ON)
if(SILK_BUILD_BENCH)
  file(GLOB SILK_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  foreach(src IN LISTS SILK_BENCH_SOURCES)
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE silk_core nlohmann_json::nlohmann_json)
    target_compile_options(${name} PRIVATE -Wall -Wextra -Werror)
    target_compile_definitions(${name} PRIVATE SILK_DEFAULT_MODEL="${CMAKE_CURRENT_SOURCE_DIR}/models/silk-small-bandai.safetensors")
  endforeach()
endif()

if(SILK_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
