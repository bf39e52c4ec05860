# The WebAssembly module of the core: silk-core.mjs (an ES module factory, the Emscripten
# glue) and silk-core.wasm, built into this build folder. scripts/build wasm copies both into
# web/dist/, where web/silk.js loads them.
add_executable(silk_wasm bindings.cpp)
target_link_libraries(silk_wasm PRIVATE silk_core)
target_compile_options(silk_wasm PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror)
set_target_properties(silk_wasm PROPERTIES OUTPUT_NAME silk-core SUFFIX .mjs)
target_link_options(silk_wasm PRIVATE
  --bind
  # An ES module exporting a factory; `web` and `worker` only: Emscripten 3.1.6's Node branch
  # needs require/__dirname, which an ES module lacks, so under Node web/silk.js reads the
  # .wasm itself and passes it in as wasmBinary.
  -sMODULARIZE=1 -sEXPORT_ES6=1 -sEXPORT_NAME=createSilkCore -sENVIRONMENT=web,worker
  # Clips of any length: the heap grows as they need.
  -sALLOW_MEMORY_GROWTH=1
  # No file system: everything arrives as bytes or text.
  -sFILESYSTEM=0)
