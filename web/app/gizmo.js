// The handle an edit is dragged with (three.js TransformControls) and picking a joint by a
// click on the figure. It knows nothing of clips: it is put somewhere in the world in one of
// four tools and reports, as it is dragged and when it is let go, how far it moved and turned
// since it was grabbed; a click near a drawn joint reports the joint.
//   move    arrows and a square on the ground plane (no height)
//   turn    one ring about the vertical
//   reach   arrows and squares in every direction (a hand or a foot goes anywhere)
//   rotate  rings about each axis and a trackball, in world axes
import * as THREE from 'three';
import { TransformControls } from 'three/addons/controls/TransformControls.js';

const TOOLS = {
  move: { mode: 'translate', show: { showX: true, showY: false, showZ: true } },
  turn: { mode: 'rotate', show: { showX: false, showY: true, showZ: false } },
  reach: { mode: 'translate', show: { showX: true, showY: true, showZ: true } },
  rotate: { mode: 'rotate', show: { showX: true, showY: true, showZ: true } },
};
/** How far (CSS pixels) from a joint a click picks it, and how far a click may wander. */
const PICK_RADIUS = 18, CLICK_SLOP = 4;

export class Gizmo {
  /**
   * scene, camera, canvas (the renderer's DOM element), orbit (the camera's OrbitControls,
   * held still while the handle is dragged), render() to ask for a frame, joints() the figure's
   * { joints: Vector3[] (world), drawn: indices } now. onDrag and onDrop get { grab, at, shift,
   * turn, time }: which grab of the handle it is (a number), where the handle was grabbed
   * (Vector3), how far it moved and how it turned since (Vector3, Quaternion), in the world, and
   * when the pointer event that moved it came (performance.now()'s clock); onPick(joint) a click.
   */
  constructor({ scene, camera, canvas, orbit, render, joints }, { onDrag, onDrop, onPick }) {
    Object.assign(this, { camera, canvas, orbit, render, joints, onDrag, onDrop, onPick });
    this.target = new THREE.Object3D();  // what the controls move; the edit reads its motion
    scene.add(this.target);
    // When the pointer moved, not when it was handled: listened to before the controls' own.
    this.eventTime = 0;
    canvas.addEventListener('pointermove', (e) => { this.eventTime = e.timeStamp; }, { capture: true });
    this.controls = new TransformControls(camera, canvas);
    this.controls.setSpace('world');
    this.controls.size = 0.9;
    this.helper = this.controls.getHelper();
    scene.add(this.helper);
    this.tool = null;
    this.start = new THREE.Vector3();
    this.grabs = 0;
    this.moved = false;
    // While dragged, the handle is drawn with the in-between its step asks for, in that frame:
    // a frame of its own would hold the page's thread (on software WebGL, tens of milliseconds)
    // while the Worker's answer waits, and the figure would lag the handle.
    this.controls.addEventListener('change', () => { if (!this.controls.dragging) render(); });
    this.controls.addEventListener('dragging-changed', (e) => { orbit.enabled = !e.value; });
    this.controls.addEventListener('mouseDown', () => {
      this.start.copy(this.target.position);
      this.grabs += 1;
      this.moved = false;
    });
    this.controls.addEventListener('objectChange', () => {
      this.moved = true;
      this.onDrag(this.#motion());
    });
    this.controls.addEventListener('mouseUp', () => {
      if (this.moved) this.onDrop(this.#motion());  // a click on a handle edits nothing
      this.moved = false;
    });
    this.#watchClicks();
    this.hide();
  }

  get dragging() { return this.controls.dragging; }

  /** Puts the handle at `at` (world) in `tool` ('move', 'turn', 'reach' or 'rotate'), unturned. */
  show(tool, at) {
    if (this.dragging) return;
    const { mode, show } = TOOLS[tool];
    this.tool = tool;
    this.target.position.copy(at);
    this.target.quaternion.identity();
    this.target.updateMatrixWorld();
    this.controls.setMode(mode);
    Object.assign(this.controls, show);
    if (this.controls.object !== this.target) this.controls.attach(this.target);
    this.helper.visible = true;
    this.render();
  }

  hide() {
    if (this.dragging) return;
    this.tool = null;
    this.controls.detach();
    this.helper.visible = false;
    this.render();
  }

  #motion() {
    return { grab: this.grabs, at: this.start.clone(), shift: this.target.position.clone().sub(this.start), turn: this.target.quaternion.clone(), time: this.eventTime };
  }

  /**
   * A click (press and release in place) picks the nearest drawn joint, on a handle too: the
   * handles lie over the figure, and a handle that did not move edited nothing.
   */
  #watchClicks() {
    let down = null;
    this.canvas.addEventListener('pointerdown', (e) => {
      down = e.button === 0 ? { x: e.clientX, y: e.clientY, moved: false } : null;
    });
    this.controls.addEventListener('objectChange', () => { if (down) down.moved = true; });
    this.canvas.addEventListener('pointerup', (e) => {
      const click = down && !down.moved && Math.hypot(e.clientX - down.x, e.clientY - down.y) <= CLICK_SLOP;
      down = null;
      if (!click) return;
      const joint = this.jointAt(e.clientX, e.clientY);
      if (joint >= 0) this.onPick(joint);
    });
  }

  /** The drawn joint nearest to a point of the page (client pixels), within PICK_RADIUS; -1 if none. */
  jointAt(x, y) {
    const shown = this.joints();
    if (!shown) return -1;
    let best = -1, nearest = PICK_RADIUS;
    for (const j of shown.drawn) {
      const p = this.screenPoint(shown.joints[j]);
      const d = p ? Math.hypot(p.x - x, p.y - y) : Infinity;
      if (d < nearest) [best, nearest] = [j, d];
    }
    return best;
  }

  /** Where a world point is on the page (client pixels), or null behind the camera. */
  screenPoint(world) {
    const r = this.canvas.getBoundingClientRect(), p = world.clone().project(this.camera);
    if (p.z > 1) return null;
    return { x: r.left + ((p.x + 1) / 2) * r.width, y: r.top + ((1 - p.y) / 2) * r.height };
  }

  /**
   * A point of the page (client pixels) where the handle `axis` ('X', 'XZ', 'Y', ...) is
   * grabbed, found as a mouse finds it: the controls' own hover test over a grid around the
   * handle, the middle of where it answers. For tests and benches; null where it is not shown.
   */
  handlePoint(axis) {
    if (!this.tool) return null;
    this.helper.updateMatrixWorld(true);
    const r = this.canvas.getBoundingClientRect(), centre = this.screenPoint(this.target.position);
    if (!centre) return null;
    const hits = [];
    const reach = Math.min(r.width, r.height) / 3, step = Math.max(2, reach / 40);
    for (let dy = -reach; dy <= reach; dy += step)
      for (let dx = -reach; dx <= reach; dx += step) {
        const x = centre.x + dx, y = centre.y + dy;
        this.controls.pointerHover({ x: ((x - r.left) / r.width) * 2 - 1, y: -((y - r.top) / r.height) * 2 + 1, button: -1 });
        if (this.controls.axis === axis) hits.push({ x, y });
      }
    this.controls.axis = null;
    if (!hits.length) return null;
    const mean = hits.reduce((m, p) => ({ x: m.x + p.x / hits.length, y: m.y + p.y / hits.length }), { x: 0, y: 0 });
    return hits.reduce((a, b) => (Math.hypot(a.x - mean.x, a.y - mean.y) <= Math.hypot(b.x - mean.x, b.y - mean.y) ? a : b));
  }
}
