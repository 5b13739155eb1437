import { Viewer } from './Viewer.js';

const viewer = new Viewer(document.querySelector('.viewer'));
viewer.open().catch((e) => {
  const line = document.querySelector('.errors');
  line.hidden = false;
  line.textContent = e.message;
  console.error(e);
});
