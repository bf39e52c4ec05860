# Header-only dependencies of the WebAssembly build: GLM and nlohmann/json, the same Debian
# packages the native build uses.
#
# Emscripten's toolchain confines find_package to its own sysroot, and the packages install
# into the host's include folder, which must never be on a wasm include path as a whole: its
# libc headers would shadow Emscripten's. So each library's own header folder is found on the
# host and linked, alone, into <build>/deps/include, which becomes the include path.
set(SILK_HOST_PREFIX /usr CACHE PATH "Where the host's packages install their headers (Debian: /usr)")
set(SILK_WASM_DEPS ${CMAKE_BINARY_DIR}/deps/include)
file(MAKE_DIRECTORY ${SILK_WASM_DEPS})

# silk_host_headers(<target> <folder> <a header inside it> [suffix below the include folder])
function(silk_host_headers target folder header)
  find_path(SILK_HOST_${folder} ${folder}/${header} PATHS ${SILK_HOST_PREFIX}/include PATH_SUFFIXES ${ARGN}
            NO_DEFAULT_PATH NO_CMAKE_FIND_ROOT_PATH)
  if(NOT SILK_HOST_${folder})
    message(FATAL_ERROR "${folder}/${header} not found: run scripts/install-deps")
  endif()
  file(CREATE_LINK ${SILK_HOST_${folder}}/${folder} ${SILK_WASM_DEPS}/${folder} SYMBOLIC)
  add_library(${target} INTERFACE IMPORTED)
  set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${SILK_WASM_DEPS})
endfunction()

silk_host_headers(glm::glm glm glm.hpp)
silk_host_headers(nlohmann_json::nlohmann_json nlohmann json.hpp)

# Every object of the wasm build:
#  * wasm SIMD: the network's kernels (core/src/gemm.cpp) have a WebAssembly SIMD128 path,
#    and clang's auto-vectoriser uses it for the rest of the core's loops.
#  * C++ exceptions that can be caught, so the bindings can turn a silk::Error into a
#    JavaScript Error with its message. WebAssembly's own exception handling rather than
#    Emscripten's JavaScript emulation (-fexceptions): no JavaScript trampoline around every
#    call that may throw, which takes a third off the features and the reconstruction. Every
#    browser since 2022 (Chrome 95, Firefox 100, Safari 15.2) and Node 17 run it.
add_compile_options(-msimd128 -fwasm-exceptions)
add_link_options(-fwasm-exceptions)
