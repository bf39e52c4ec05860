// Every export and member that silk.d.ts, ort.d.ts and gltf.d.ts declare, used as a TypeScript app would
// (type-checked by tests/browser/bundle.test.mjs with `tsc --noEmit`, never run). Lines
// marked as expected errors are misuses the declarations must refuse.
import {
  Clip, MAX_GAP_LIMIT, createSilk, defaultModelUrl,
  type BodyMapping, type Bytes, type ClipLimits, type CreateSilkOptions, type Fit, type Gap, type IkMode,
  type InbetweenOptions, type InbetweenResult, type JoinOptions, type JoinedClips, type LimbEnd, type LimbSpec, type Limits, type MappedPart, type MappingSpec,
  type Method, type Metrics, type ModelInfo, type MoveOptions, type NetworkBackend, type Plan, type PlannedGap, type Poses, type Silk,
  type Skeleton, type SkeletonProfile, type Vector3,
} from 'silk-web';
import { createOrtNetwork, ortBackend } from 'silk-web/ort';
import { motionOf, toGlb, type GlbOptions, type Motion } from 'silk-web/gltf';

export async function everything(text: string, modelBytes: Bytes, onnxBytes: Uint8Array): Promise<string[]> {
  const options: CreateSilkOptions = {
    modelBytes, modelUrl: defaultModelUrl, modelName: 'model', backend: 'wasm', maxGap: Math.min(120, MAX_GAP_LIMIT),
    wasmBinary: new ArrayBuffer(0), wasmUrl: 'silk-core.wasm', onnxBytes, onnxUrl: new URL('m.onnx', 'https://x/'),
    ortWasmPaths: '/ort/',
  };
  const silk: Silk = await createSilk(options);
  const backend: NetworkBackend = ortBackend;
  const viaOrt: Silk = await createSilk({ backend, modelBytes: null });
  const network = await createOrtNetwork(onnxBytes, { wasmPaths: { wasm: '/ort.wasm' } });
  const rows: Float32Array = await network.run(new Float32Array(4), 1);
  network.dispose();
  // @ts-expect-error: the ONNX Runtime backend is an import of its own, not a name
  await createSilk({ backend: 'ort' });

  const name: string = silk.backend;
  const maxGap: number = silk.maxGap;
  const info: ModelInfo | null = silk.model;
  if (info) {
    const { source, preset, profile, joints, context, velocityMode, outputMode, layers, heads, dModel, dFF, dIn, dOut, training } = info;
    console.log(source, preset, profile, joints, context, velocityMode, outputMode, layers, heads, dModel, dFF, dIn, dOut, training);
  }
  const limits: Limits = silk.limits;
  const ik: readonly IkMode[] = silk.ikModes;
  const defaultIk: IkMode = silk.defaultIk;
  const defaultMirror: boolean = silk.defaultMirror;

  const clip: Clip = silk.parseBvh(text, 'walk.bvh');
  const clipLimits: ClipLimits = silk.limitsFor(clip);
  const atRate: ClipLimits = silk.limitsFor(1 / 120);
  const direct: boolean = silk.fitsDirectly(clip);
  const fit: Fit = silk.fit(clip);
  const keys: Int32Array = silk.parseKeys('0-9,40', clip.frames);

  const skeleton: Skeleton = clip.skeleton;
  const names: string[] = skeleton.names;
  const parents: Int32Array = skeleton.parents;
  const offsets: Float64Array = skeleton.offsets;
  const channels: string[] = skeleton.channels;
  const profile: SkeletonProfile = clip.profile;
  const mapping: BodyMapping | null = clip.mapping;
  if (mapping) {
    const part: MappedPart = mapping.parts[0];
    console.log(part.part, part.joint, part.index, part.reason, mapping.joints['left thigh'], mapping.up, mapping.upVector,
      mapping.forward, mapping.json, mapping.givenBy);
  }
  const limb: LimbSpec = { upper_arm: 'a', forearm: 'b', hand: 'c', thigh: 'd', shin: 'e', foot: 'f', clavicle: null, toe: 'g' };
  const spec: MappingSpec = { hips: 'Hips', spine: ['Spine'], neck: 'Neck', head: 'Head', left: limb, right: limb, up: 'y' };
  clip.setMapping(spec, 'my mapping');
  clip.setMapping(JSON.stringify(spec));
  clip.setMapping(null);
  const why: string = clip.mappingError;
  const seconds: number = clip.duration + clip.frameTime;

  const method: Method = 'silk';
  const run: InbetweenOptions = { method, ik: 'limbs', mirror: !defaultMirror, mapping: spec, skipLongGaps: true };
  const plan: Plan = silk.plan(clip, keys, run);
  const first: PlannedGap = plan.gaps[0];
  console.log(plan.limits.maxGap, plan.filled, plan.unusable, first.modelFrames, first.usable, first.reason,
    first.contextBeforeClip, first.contextNotKeys.length);
  const result: InbetweenResult = await silk.inbetween(clip, '0-9,40', run);
  const again: InbetweenResult = silk.inbetweenSync(clip, [0, 9, 40], { method: 'interp' });
  const gaps: Gap[] = [...result.gaps, ...result.skipped];
  const flags: Uint8Array = result.filled;
  console.log(result.ms, result.coreMs, result.retargeting, again.gaps.length);
  // @ts-expect-error: no such method
  silk.inbetweenSync(clip, '0,5', { method: 'spline' });

  const filled: Clip = result.clip;
  const local: Float64Array = filled.localRotations();
  filled.setLocal(local, filled.localPositions());
  filled.setLocal(Array.from(local));
  const J = names.length;
  filled.setPose(3, local.subarray(0, 4 * J), filled.localPositions().subarray(0, 3 * J));
  filled.setPose(3, Array.from(local.subarray(0, 4 * J)));
  filled.turnJoint(3, 2, [Math.cos(0.1), 0, Math.sin(0.1), 0]);
  filled.turnJoint(3, names[2], new Float64Array([1, 0, 0, 0]));
  // @ts-expect-error: a joint is its index or its name
  filled.turnJoint(3, [2], [1, 0, 0, 0]);
  const move: MoveOptions = { pivot: [0, 0, 0], yaw: 0.5, shift: new Float64Array(3) };
  filled.moveFrames(10, filled.frames - 1, move);
  filled.moveFrames(0, 0);
  const end: LimbEnd = 'left hand';
  const target: Vector3 = [10, 100, 20];
  filled.reach(5, end, target);
  // @ts-expect-error: a limb end is a hand or a foot
  filled.reach(5, 'left paw', target);
  const join: JoinOptions = { transition: 30 };
  const joined: JoinedClips = silk.joinClips(clip, filled, join);
  const joinKeys: Int32Array = joined.keys;
  console.log(joined.transitionStart + joined.transitionFrames + joinKeys.length);
  joined.clip.dispose();
  const world: Poses = filled.globalPoses();
  const positions: Float64Array = filled.globalPositions();
  const bvh: string = filled.toBvh() + filled.clone().toBvh({ fresh: true });
  const motion: Motion = motionOf(filled);
  const glbOptions: GlbOptions = { scale: 0.01 };
  const glb: ArrayBuffer = await toGlb(filled, glbOptions);
  const glbOfMotion: ArrayBuffer = await toGlb(motion);
  console.log(motion.name, motion.frameTime, motion.names, motion.parents, motion.offsets, motion.hip, motion.up,
    motion.rotations, motion.positions, glb.byteLength + glbOfMotion.byteLength);
  // @ts-expect-error: the scale is a number of metres per clip unit
  await toGlb(filled, { scale: '0.01' });

  const metrics: Metrics = silk.metrics;
  const score = metrics.l2q(world.rotations, world.rotations, names.length) +
    metrics.l2p(positions, positions, names.length, new Float64Array(names.length * 3)) +
    metrics.npss(world.rotations, world.rotations, names.length, 30);

  for (const c of [filled, again.clip, clip]) c.dispose();
  silk.dispose();
  viaOrt.dispose();
  return [name, String(maxGap + limits.maxGapSeconds + limits.contextSeconds + clipLimits.frameTime + atRate.fps), ik.join(),
    defaultIk, String(direct && fit.runs && fit.direct), fit.reason, String(parents.length + offsets.length + rows.length),
    channels.join(), profile.name + profile.known + profile.hip + profile.forward.length + profile.message, why,
    String(seconds + gaps.length + flags.length + score), bvh];
}
