// TypeScript declarations of web/ort.js ('silk-web/ort'): the ONNX Runtime Web backend, an
// import of its own so that bundles without it leave ONNX Runtime out.
import type { NetworkBackend } from './silk.js';

/** createSilk({ backend: ortBackend }): ONNX Runtime Web runs the network; silk.backend is 'ort'. */
export const ortBackend: NetworkBackend;

/** The network of an .onnx model on ONNX Runtime Web (one thread). */
export function createOrtNetwork(onnxBytes: Uint8Array, options?: { wasmPaths?: string | Record<string, string> }): ReturnType<NetworkBackend['createNetwork']>;
