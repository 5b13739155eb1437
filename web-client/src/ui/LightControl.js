// A disc that sets a light direction (Virtual Inspector's light trackball): the point pressed on
// the disc is the light's direction seen from the viewer, (x, y) on the unit disc and z towards
// the viewer. Mouse and touch; calls onChange(directionInViewSpace: [x,y,z]).
export class LightControl {
  constructor(canvas, { onChange }) {
    this.canvas = canvas;
    this.onChange = onChange;
    this.direction = [0.5, 0.5, Math.sqrt(0.5)];
    canvas.style.touchAction = 'none';
    let dragging = false;
    const set = (e) => {
      const r = canvas.getBoundingClientRect();
      let x = ((e.clientX - r.left) / r.width) * 2 - 1;
      let y = -(((e.clientY - r.top) / r.height) * 2 - 1);
      const l = Math.hypot(x, y);
      if (l > 1) {
        x /= l;
        y /= l;
      }
      this.direction = [x, y, Math.sqrt(Math.max(0, 1 - x * x - y * y))];
      this.draw();
      this.onChange(this.direction);
    };
    canvas.addEventListener('pointerdown', (e) => {
      dragging = true;
      canvas.setPointerCapture(e.pointerId);
      set(e);
    });
    canvas.addEventListener('pointermove', (e) => dragging && set(e));
    canvas.addEventListener('pointerup', () => (dragging = false));
    this.draw();
  }

  /** Rotates the direction by a drag of (dx, dy) pixels (a light trackball on the main view). */
  rotateBy(dx, dy, size) {
    let [x, y] = this.direction;
    x += (2 * dx) / size;
    y -= (2 * dy) / size;
    const l = Math.hypot(x, y);
    if (l > 1) {
      x /= l;
      y /= l;
    }
    this.direction = [x, y, Math.sqrt(Math.max(0, 1 - x * x - y * y))];
    this.draw();
    this.onChange(this.direction);
  }

  draw() {
    const c = this.canvas.getContext('2d');
    const w = this.canvas.width;
    const h = this.canvas.height;
    c.clearRect(0, 0, w, h);
    const [x, y] = this.direction;
    const g = c.createRadialGradient(w / 2 + (x * w) / 3, h / 2 - (y * h) / 3, 2, w / 2, h / 2, w / 2);
    g.addColorStop(0, '#fff');
    g.addColorStop(1, '#333');
    c.fillStyle = g;
    c.beginPath();
    c.arc(w / 2, h / 2, w / 2 - 1, 0, Math.PI * 2);
    c.fill();
    c.fillStyle = '#fc0';
    c.beginPath();
    c.arc(w / 2 + (x * (w / 2 - 4)), h / 2 - (y * (h / 2 - 4)), 4, 0, Math.PI * 2);
    c.fill();
  }
}
