// The slider's keys (sliderkeys.js), as WAI-ARIA's slider pattern lists them.

import assert from "node:assert/strict";
import { test } from "node:test";
import { BIG_STEP, sliderKeyValue } from "../../web/static/trials/sliderkeys.js";

const scale = { min: 0, max: 100, step: 1 };
const press = (key, value, options = {}) =>
  sliderKeyValue({ key, shiftKey: Boolean(options.shift) }, value, scale, options.rtl);

test("Home goes to the minimum and End to the maximum, from anywhere", () => {
  assert.equal(press("Home", 50), 0);
  assert.equal(press("End", 50), 100);
  assert.equal(press("Home", 0), 0);
});

test("Page Up and Page Down move a big step, as Shift with an arrow does", () => {
  assert.equal(BIG_STEP, 10);
  assert.equal(press("PageUp", 50), 60);
  assert.equal(press("PageDown", 50), 40);
  assert.equal(press("ArrowRight", 50, { shift: true }), 60);
  assert.equal(press("ArrowDown", 50, { shift: true }), 40);
});

test("the arrows move one step and stop at the ends", () => {
  assert.equal(press("ArrowUp", 50), 51);
  assert.equal(press("ArrowLeft", 50), 49);
  assert.equal(press("PageUp", 95), 100);
  assert.equal(press("ArrowDown", 0), 0);
});

test("in a right-to-left page the sideways arrows swap, the others do not", () => {
  assert.equal(press("ArrowRight", 50, { rtl: true }), 49);
  assert.equal(press("ArrowLeft", 50, { rtl: true }), 51);
  assert.equal(press("PageUp", 50, { rtl: true }), 60);
  assert.equal(press("End", 50, { rtl: true }), 100);
});

test("a step of the scale's own size", () => {
  const coarse = { min: 1, max: 9, step: 2 };
  assert.equal(sliderKeyValue({ key: "ArrowUp" }, 5, coarse), 7);
  assert.equal(sliderKeyValue({ key: "PageDown" }, 5, coarse), 1);
});

test("other keys are not the slider's", () => {
  for (const key of ["Enter", "a", "Tab", " "]) assert.equal(press(key, 50), null);
});
