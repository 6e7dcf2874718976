// DOM writes that touch the page only when what it shows changes: an unchanged text or class costs no
// style, layout or paint (the render loop writes some forty of them per frame, most of them unchanged).
const cache = new Map();

export const el = sel => {
  let e = cache.get(sel);
  if (!e) cache.set(sel, e = document.querySelector(sel));
  return e;
};

export function setText(e, text) {
  if (typeof e === "string") e = el(e);
  if (e.__text !== text) { e.__text = text; e.textContent = text; }
}

export function setClass(e, name) {
  if (typeof e === "string") e = el(e);
  if (e.className !== name) e.className = name;
}
