// The network on ONNX Runtime Web, an opt-in import ('silk-web/ort'): the same model exported
// to .onnx, run by onnxruntime-web's wasm backend on one thread. Only the network runs here;
// the features and the reconstruction stay in the wasm core, so both backends read and write
// the same tokens. silk.js never imports this file, so a bundle that does not either leaves
// ONNX Runtime (and its 29 MB .wasm) out.
//
//   import { createSilk } from 'silk-web';
//   import { ortBackend } from 'silk-web/ort';
//   const silk = await createSilk({ backend: ortBackend });   // silk.backend === 'ort'

/** createSilk's backend option for ONNX Runtime Web. */
export const ortBackend = Object.freeze({ name: 'ort', createNetwork: createOrtNetwork });

/**
 * A network whose run(tokens, count) resolves to the output rows (Float32Array). `wasmPaths`,
 * when given, tells ONNX Runtime where its own .wasm files are served (ort.env.wasm.wasmPaths).
 */
export async function createOrtNetwork(onnxBytes, { wasmPaths } = {}) {
  const ort = await import('onnxruntime-web');
  // One thread: no SharedArrayBuffer (no cross-origin isolation needed), the wasm core's setting.
  ort.env.wasm.numThreads = 1;
  if (wasmPaths) ort.env.wasm.wasmPaths = wasmPaths;
  const session = await ort.InferenceSession.create(onnxBytes, { executionProviders: ['wasm'] });
  const [input] = session.inputNames, [output] = session.outputNames;
  const width = (count, tokens) => tokens.length / count;
  let queue = Promise.resolve();  // one run at a time: a session is not reentrant

  return {
    run(tokens, count) {
      const result = queue.then(async () => {
        const feeds = { [input]: new ort.Tensor('float32', tokens, [1, count, width(count, tokens)]) };
        const outputs = await session.run(feeds);
        return outputs[output].data;
      });
      queue = result.catch(() => {});
      return result;
    },
    dispose() { return session.release(); },
  };
}
