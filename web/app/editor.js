// Editing the key shown: which tool, which joint, and what a drag of the gizmo asks the core to
// do, as the Worker's edits ({ kind: 'move' | 'reach' | 'turn', ... }, see worker.js). The
// poses are changed by the core alone; this only says which frames, by how much, and where to.
//   move    the key (and the keys next to it: SILK's context reads them as one) slid on the ground
//   turn    the same turned about the vertical through the hips
//   reach   a hand or a foot dragged; its limb follows by the core's two-bone IK
//   rotate  one joint turned, what hangs below it along
// Moving or turning the last keys carries every later frame along (the checkbox), so that the
// take does not jump after them.
import { Gizmo } from './gizmo.js';

const ENDS = ['left hand', 'right hand', 'left foot', 'right foot'];
const HOW = {
  move: 'drag the arrows or the square to move the character on the ground',
  turn: 'drag the ring to turn the character about the vertical',
};

export class KeyEditor {
  /**
   * viewer (its scene, camera, canvas, orbit controls and shownJoints()); the page's radio
   * buttons of the tools, the carry checkbox and an element for hints; onPreview(change, time)
   * while a drag goes on (time: when the pointer moved), onCommit(change) when it ends.
   */
  constructor(viewer, { tools, carry, hint }, { onPreview, onCommit }) {
    Object.assign(this, { viewer, tools: [...tools], carry, hint, onPreview, onCommit });
    this.gizmo = new Gizmo({
      scene: viewer.scene, camera: viewer.camera, canvas: viewer.canvas, orbit: viewer.controls,
      render: () => viewer.requestRender(), joints: () => viewer.shownJoints(),
    }, {
      onDrag: (motion) => this.#drag(motion, false),
      onDrop: (motion) => this.#drag(motion, true),
      onPick: (joint) => this.#pick(joint),
    });
    this.clip = null;
    this.parts = new Map();
    this.view = { frame: 0, flags: null, enabled: false };
    this.end = 'right hand';
    this.joint = -1;
    this.grab = null;  // what the drag under way edits, fixed when it began
    for (const radio of this.tools) radio.addEventListener('change', () => this.update());
    carry.addEventListener('change', () => this.update());
  }

  get tool() { return this.tools.find((r) => r.checked)?.value ?? 'move'; }
  get dragging() { return this.gizmo.dragging; }

  /** A clip as the Worker describes it: its joints, hips and body parts. */
  setClip(clip) {
    const same = this.clip && this.clip.names.join('\n') === clip.names.join('\n');
    this.clip = clip;
    this.parts = new Map((clip.mapping?.parts ?? []).map((p) => [p.part, p.index]));
    this.hip = this.parts.get('hips') ?? Math.max(0, clip.profile.hip);
    if (!same) this.joint = this.parts.get('right forearm') ?? this.hip;
  }

  /**
   * What is shown: { frame, flags (a Uint8Array, 1 at keys), enabled (a clip, not playing,
   * nothing loading) }, any of them. Puts the gizmo on the key, or hides it and says why; a
   * drag under way is left alone.
   */
  update(view = {}) {
    Object.assign(this.view, view);
    if (this.dragging) return;
    const { frame, flags, enabled } = this.view, tool = this.tool;
    const hide = (text) => {
      this.gizmo.hide();
      this.hint.textContent = text;
    };
    if (!this.clip || !flags || !enabled) return hide(this.clip ? 'Pause to edit a key.' : '');
    if (!flags[frame]) return hide(`Frame ${frame} is not a key. Go to a key to edit it: click the ruler above it, or press [ or ].`);
    if (tool === 'reach' && !this.parts.has(this.end))
      return hide(`Hands and feet are found through the skeleton's body parts, and this one has none (${this.clip.mappingError || 'no mapping'}).`);
    const shown = this.viewer.shownJoints();
    if (!shown) return hide('');
    this.gizmo.show(tool, shown.joints[this.#handleJoint(tool)]);
    if (tool === 'reach') this.hint.textContent = `Key ${frame}: drag the ${this.end} where it should be; its limb follows. Click another hand or foot to choose it.`;
    else if (tool === 'rotate') this.hint.textContent = `Key ${frame}: turn ${this.clip.names[this.joint]} with the rings. Click another joint to choose it.`;
    else {
      const { first, last, carried } = this.#frames();
      const which = first === last ? `Key ${frame}` : `Key ${frame} (frames ${first}-${last}${carried ? ': the frames after the last key come along' : ''})`;
      this.hint.textContent = `${which}: ${HOW[tool]}.`;
    }
  }

  /** The joint the gizmo sits on for `tool`. */
  #handleJoint(tool) {
    if (tool === 'reach') return this.parts.get(this.end);
    if (tool === 'rotate') return this.joint;
    return this.hip;
  }

  /**
   * The frames a move or a turn takes along: the run of keys around the frame shown, and,
   * when that run holds the last key and carry is on, every frame after it (carried).
   */
  #frames() {
    const { frame: f, flags } = this.view;
    let first = f, last = f;
    while (first > 0 && flags[first - 1]) --first;
    while (last + 1 < flags.length && flags[last + 1]) ++last;
    const lastKey = flags.lastIndexOf(1) === last;
    const end = this.carry.checked && lastKey ? flags.length - 1 : last;
    return { first, last: end, carried: end > last };
  }

  #drag({ grab, at, shift, turn, time }, done) {
    const shown = this.viewer.shownJoints();
    if (!shown) return;
    if (this.grab?.id !== grab)
      this.grab = { id: grab, frame: this.view.frame, tool: this.gizmo.tool, end: this.end, joint: this.joint, ...this.#frames() };
    const g = this.grab;
    // The clip's coordinates are the world's less the figure's offset (side by side).
    const inClip = (v) => v.clone().sub(shown.offset).toArray();
    let change;
    if (g.tool === 'move') change = { kind: 'move', first: g.first, last: g.last, shift: [shift.x, 0, shift.z] };
    else if (g.tool === 'turn') change = { kind: 'move', first: g.first, last: g.last, pivot: inClip(at), yaw: 2 * Math.atan2(turn.y, turn.w) };
    else if (g.tool === 'reach') change = { kind: 'reach', frame: g.frame, end: g.end, target: inClip(at.clone().add(shift)) };
    else change = { kind: 'turn', frame: g.frame, joint: g.joint, turn: [turn.w, turn.x, turn.y, turn.z] };
    if (done) this.onCommit(change);
    else this.onPreview(change, time);
  }

  #pick(joint) {
    const tool = this.tool;
    if (tool === 'reach') {
      const end = ENDS.find((e) => this.parts.get(e) === joint);
      if (!end) return;
      this.end = end;
    } else if (tool === 'rotate') {
      this.joint = joint;
    } else {
      return;
    }
    this.update();
  }
}
