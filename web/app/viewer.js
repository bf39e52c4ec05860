// The 3D view (three.js): a ground grid with the figures' shadows, an orbit camera, and two
// figures (body.js) drawn from the core's forward kinematics (joint positions per frame from the
// Worker; three's BVHLoader is not used, it folds position channels into the OFFSETs): the take
// and the in-between, side by side or overlaid (the take as a ghost). A badge marks the frames
// the in-between generated.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

import { Body } from './body.js';

const BACKGROUND = 0x15181d;

/**
 * Each figure's colours (sRGB), its left side light and its right side dark: the in-between at
 * a key (blue) and at a generated frame (orange), the take (grey), the take as a ghost.
 */
export const PALETTES = {
  key: { left: 0x9fd4ff, middle: 0x4aa3ff, right: 0x1c5dab },
  filled: { left: 0xffd3a1, middle: 0xff9f43, right: 0xb85a10 },
  take: { left: 0xf4f6f9, middle: 0xc4cad3, right: 0x7a828e },
  ghost: { left: 0xc0c8d2, middle: 0x9aa4b2, right: 0x6b7480 },
};

/**
 * The ground's material: a grid texture on a plane (software WebGL drops some of GridHelper's
 * lines at grazing angles; triangles always draw).
 */
function gridMaterial(software) {
  const canvas = document.createElement('canvas');
  canvas.width = canvas.height = 64;
  const g = canvas.getContext('2d');
  g.fillStyle = '#1b1f25';
  g.fillRect(0, 0, 64, 64);
  g.fillStyle = '#4a5361';
  g.fillRect(0, 0, 64, 2);
  g.fillRect(0, 0, 2, 64);
  const texture = new THREE.CanvasTexture(canvas);
  texture.wrapS = texture.wrapT = THREE.RepeatWrapping;
  if (software) {
    // Mipmaps and anisotropic filtering cost ~100 ms a frame on software WebGL (SwiftShader).
    texture.generateMipmaps = false;
    texture.minFilter = THREE.LinearFilter;
  } else {
    texture.anisotropy = 8;
  }
  texture.colorSpace = THREE.SRGBColorSpace;
  return new THREE.MeshBasicMaterial({ map: texture });
}

/** True when WebGL is a software renderer (SwiftShader, llvmpipe): every pixel costs CPU time. */
function softwareWebGl() {
  try {
    const gl = document.createElement('canvas').getContext('webgl2');
    const info = gl?.getExtension('WEBGL_debug_renderer_info');
    const name = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : '';
    gl?.getExtension('WEBGL_lose_context')?.loseContext();
    return /swiftshader|llvmpipe|softpipe|software/i.test(name);
  } catch {
    return false;
  }
}

/** The badge over the view that marks a generated frame (the in-between's, not the take's). */
function generatedBadge(canvas) {
  const badge = document.createElement('div');
  badge.className = 'generated-badge';
  badge.dataset.testid = 'generated-badge';
  badge.textContent = 'generated frame';
  badge.hidden = true;
  canvas.parentElement?.append(badge);
  return badge;
}

export class Viewer {
  constructor(canvas) {
    this.canvas = canvas;
    // On software WebGL: no multisampling and one pixel per CSS pixel, so a frame stays cheap.
    this.software = softwareWebGl();
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !this.software });
    this.renderer.setPixelRatio(this.software ? 1 : Math.min(2, window.devicePixelRatio || 1));
    this.renderer.setClearColor(BACKGROUND);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(40, 1, 1, 100000);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.enableDamping = false;
    this.controls.addEventListener('change', () => this.requestRender());
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x303040, 2.2));
    // The sun casts the figures' shadows; it moves with them (show()), so its shadow map only
    // covers the ground around them. One sample per pixel on software WebGL, soft ones elsewhere.
    this.renderer.shadowMap.enabled = true;
    this.renderer.shadowMap.type = this.software ? THREE.BasicShadowMap : THREE.PCFSoftShadowMap;
    // Drawn again only when the figures move (show()): orbiting the camera leaves them as they are.
    this.renderer.shadowMap.autoUpdate = false;
    this.sun = new THREE.DirectionalLight(0xffffff, 1.5);
    this.sun.castShadow = true;
    this.sun.shadow.mapSize.setScalar(this.software ? 512 : 2048);
    this.scene.add(this.sun, this.sun.target);
    this.badge = generatedBadge(canvas);
    // Materials live as long as the viewer: a new clip reuses them, so its shaders are not
    // compiled again (that takes hundreds of milliseconds on software WebGL).
    this.materials = {
      take: new THREE.MeshStandardMaterial({ roughness: 0.6, metalness: 0 }),
      result: new THREE.MeshStandardMaterial({ roughness: 0.6, metalness: 0 }),
      grid: gridMaterial(this.software),
      // Only the shadows, over the grid (which is unlit: it cannot receive them itself).
      shadow: new THREE.ShadowMaterial({ opacity: 0.45, depthWrite: false, polygonOffset: true, polygonOffsetFactor: -1, polygonOffsetUnits: -4 }),
    };
    this.shadowGround = null;
    this.grid = null;
    this.take = null;
    this.result = null;
    this.mode = 'side';
    this.follow = true;
    this.frame = 0;
    this.filled = null;
    this.hip = 0;
    this.followAt = null;
    this.pending = false;
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  resize() {
    const w = this.canvas.clientWidth || 1, h = this.canvas.clientHeight || 1;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  /**
   * A new clip: { parents, bounds, profile, positions, mapping } from the Worker (the take's
   * positions; the mapping's parts tell the body's left from its right).
   */
  setClip(clip) {
    this.take?.dispose(this.scene);
    this.result?.dispose(this.scene);
    for (const mesh of [this.grid, this.shadowGround]) if (mesh) this.scene.remove(mesh), mesh.geometry.dispose();
    const { min, max, height, travel } = clip.bounds;
    this.height = height;
    this.hip = Math.max(0, clip.profile.hip);
    const body = { parents: Array.from(clip.parents), positions: clip.positions, height, parts: clip.mapping?.parts ?? null, hip: clip.profile.hip };
    this.take = new Body(this.scene, { ...body, material: this.materials.take });
    this.result = new Body(this.scene, { ...body, material: this.materials.result });
    this.take.positions = clip.positions;
    this.result.positions = clip.positions;
    this.filled = null;
    // Side by side: apart across the way the figure travels.
    const t = new THREE.Vector3(travel[0], 0, travel[1]);
    const across = t.length() > height * 0.2 ? new THREE.Vector3(-t.z, 0, t.x).normalize() : new THREE.Vector3(1, 0, 0);
    this.across = across.multiplyScalar(height * 0.45);
    const size = Math.max(max[0] - min[0], max[2] - min[2]) + height * 8;
    const step = Math.pow(10, Math.round(Math.log10(height / 3)));
    const divisions = Math.min(400, Math.max(10, Math.round(size / step)));
    this.materials.grid.map.repeat.set(divisions, divisions);
    this.grid = new THREE.Mesh(new THREE.PlaneGeometry(divisions * step, divisions * step), this.materials.grid);
    this.grid.rotation.x = -Math.PI / 2;
    this.grid.position.set((min[0] + max[0]) / 2, min[1], (min[2] + max[2]) / 2);
    this.scene.add(this.grid);
    this.#placeSun(height, min[1]);
    this.camera.near = height / 50;
    this.camera.far = size * 20 + height * 100;
    this.camera.updateProjectionMatrix();
    this.setMode(this.mode);
    this.frame = 0;
    const start = this.take.joint(0, this.hip);
    this.controls.target.set(start.x, min[1] + height * 0.5, start.z);
    this.camera.position.set(start.x + height * 1.5, min[1] + height * 1.6, start.z + height * 2.8);
    this.controls.update();
    this.followAt = this.#followPoint();
    this.show(0);
  }

  /** The in-between's positions (F·J·3) and which frames were generated (Uint8Array F). */
  setResult(positions, filled) {
    if (!this.result) return;
    this.result.positions = positions;
    this.filled = filled;
    this.show(this.frame);
  }

  /** The take's positions (F·J·3) after an edit of its poses: the camera and the ground stay. */
  setTake(positions) {
    if (!this.take) return;
    this.take.positions = positions;
    this.show(this.frame);
  }

  /**
   * The figure an edit works on (the in-between, or the take when only it is shown) in the
   * shown frame: its joints' world positions (Vector3s) and its offset from the clip's own
   * coordinates (side by side moves it aside), and the joints drawn (a joint above the hips is
   * not). For the gizmo and picking.
   */
  shownJoints() {
    const figure = this.mode === 'take' ? this.take : this.result;
    if (!figure?.positions) return null;
    const joints = figure.parents.map((_, j) => figure.joint(this.frame, j));
    return { joints, offset: figure.offset.clone(), drawn: [...figure.shown] };
  }

  /** 'side' (side by side), 'ghost' (the take as a ghost over the in-between), 'result' or 'take'. */
  setMode(mode) {
    this.mode = mode;
    if (!this.take) return;
    const side = mode === 'side';
    this.take.offset.copy(side ? this.across : new THREE.Vector3()).multiplyScalar(side ? -1 : 1);
    this.result.offset.copy(side ? this.across : new THREE.Vector3());
    this.take.visible = mode !== 'result';
    this.result.visible = mode !== 'take';
    const ghost = mode === 'ghost', material = this.materials.take;
    this.take.castShadow = !ghost;
    if (material.transparent !== ghost) {
      material.transparent = ghost;
      material.depthWrite = !ghost;
      material.needsUpdate = true;
    }
    material.opacity = ghost ? 0.3 : 1;
    this.take.setPalette(ghost ? PALETTES.ghost : PALETTES.take);
    this.show(this.frame);
  }

  setFollow(on) {
    this.follow = on;
    this.followAt = this.result ? this.#followPoint() : null;
  }

  #followPoint() {
    const figure = this.mode === 'take' ? this.take : this.result;
    const p = figure.joint(this.frame, this.hip);
    if (this.mode === 'side') p.sub(this.across);  // the middle of the two
    return p.setY(0);
  }

  /** Shows frame f (the camera follows the hips when follow is on). */
  show(f) {
    if (!this.take) return;
    this.frame = f;
    this.take.show(f);
    this.result.show(f);
    const generated = !!(this.filled && this.filled[f]);
    this.result.setPalette(generated ? PALETTES.filled : PALETTES.key);
    this.badge.hidden = !generated || this.mode === 'take';
    if (this.follow) {
      const p = this.#followPoint();
      if (this.followAt) {
        const d = p.clone().sub(this.followAt);
        this.camera.position.add(d);
        this.controls.target.add(d);
        this.controls.update();
      }
      this.followAt = p;
    }
    this.#sunOver(this.#followPoint());
    this.renderer.shadowMap.needsUpdate = true;
    this.requestRender();
  }

  /**
   * Sizes the sun's shadow box and the shadow-catching ground for a figure of this height on
   * this ground: as wide as the two figures side by side and their shadows (about a height long
   * from this sun), no wider, since every pixel of it costs a shadow lookup.
   */
  #placeSun(height, ground) {
    const camera = this.sun.shadow.camera, reach = height * 1.6;
    Object.assign(camera, { left: -reach, right: reach, top: reach, bottom: -reach, near: height * 0.05, far: height * 8 });
    camera.updateProjectionMatrix();
    this.sun.shadow.bias = -height * 1e-5;
    this.shadowGround = new THREE.Mesh(new THREE.PlaneGeometry(reach * 2, reach * 2), this.materials.shadow);
    this.shadowGround.rotation.x = -Math.PI / 2;
    this.shadowGround.receiveShadow = true;
    this.ground = ground;
    this.scene.add(this.shadowGround);
  }

  /** Puts the sun (high, from the front right) and the shadow-catching ground over point p. */
  #sunOver(p) {
    const h = this.height;
    this.sun.target.position.set(p.x, this.ground, p.z);
    this.sun.position.set(p.x + h * 1.5, this.ground + h * 3, p.z + h * 2.25);
    this.sun.target.updateMatrixWorld();
    this.shadowGround.position.set(p.x, this.ground, p.z);
  }

  requestRender() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.renderer.render(this.scene, this.camera);
      const waiting = this.waiting ?? [];
      this.waiting = [];
      for (const resolve of waiting) resolve(performance.now());
    });
  }

  /** Resolves (to the time) once the next frame has been drawn. */
  rendered() {
    this.requestRender();
    return new Promise((resolve) => (this.waiting ??= []).push(resolve));
  }

  /**
   * Renders now and reads the pixels back: { width, height, drawn } where drawn counts the
   * pixels that are not the background (the grid and figures), and figure the pixels in the
   * figures' colours (for the tests: a blank or broken canvas has none).
   */
  pixelStats() {
    this.renderer.render(this.scene, this.camera);
    const gl = this.renderer.getContext();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const px = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    const bg = [(BACKGROUND >> 16) & 255, (BACKGROUND >> 8) & 255, BACKGROUND & 255];
    let drawn = 0, figure = 0;
    for (let i = 0; i < px.length; i += 4) {
      const r = px[i], g = px[i + 1], b = px[i + 2];
      if (Math.abs(r - bg[0]) + Math.abs(g - bg[1]) + Math.abs(b - bg[2]) > 24) ++drawn;
      // Saturated blue or orange: the in-between figure (the grid and the take are grey).
      if (Math.max(r, g, b) - Math.min(r, g, b) > 60) ++figure;
    }
    return { width: w, height: h, drawn, figure };
  }
}
