// The rating widgets. Each declares how it is answered with the keyboard; both also work with
// the mouse or a finger. A widget calls `onAnswer(value)` once the participant has given a
// rating. The Likert scale is a labelled radio group of one evenly spaced row (any width, any
// zoom); the slider shows no thumb and no fill until it is first moved, so it suggests no value.

import { isTouch, labelWithKey } from "../participant/device.js";
import { t } from "../messages.js";
import { sliderKeyValue } from "./sliderkeys.js";

// `record` (one of several scales, `scales.js`): the widget reports each change with
// `onAnswer` and leaves the answer to the trial's own Enter or button; the Likert row is then
// one Tab stop (the point chosen, else the first), as a radio group is.
export function buildLikert(container, scale, onAnswer, labelId, _say, { record = false } = {}) {
  container.replaceChildren();
  const row = document.createElement("div");
  row.className = "likert-points";
  row.setAttribute("role", "radiogroup");
  row.setAttribute("aria-labelledby", labelId);
  row.style.setProperty("--points", String(scale.points));
  const buttons = [];
  for (let point = 1; point <= scale.points; point += 1) {
    const button = document.createElement("button");
    button.type = "button";
    button.className = "likert-point";
    button.dataset.value = String(point);
    button.setAttribute("role", "radio");
    button.setAttribute("aria-checked", "false");
    const number = document.createElement("span");
    number.className = "point-number";
    number.textContent = String(point);
    button.append(number);
    // The anchor is part of the point's name for a screen reader; on the screen it is written
    // under the row, where it may be wider than its point (see `anchors` below).
    const anchor = scale.anchors[String(point)];
    button.setAttribute("aria-label", anchor ? `${point}, ${anchor}` : String(point));
    button.addEventListener("click", () => choose(point));
    row.append(button);
    buttons.push(button);
  }
  const anchors = document.createElement("div");
  anchors.className = "likert-anchors";
  anchors.setAttribute("aria-hidden", "true");
  anchors.style.setProperty("--points", String(scale.points));
  for (const [point, text] of Object.entries(scale.anchors)) {
    const label = document.createElement("span");
    label.className = "point-anchor";
    label.textContent = text;
    label.style.gridColumn = String(point);
    const at = Number(point);
    label.dataset.align = at === 1 ? "start" : at === scale.points ? "end" : "center";
    anchors.append(label);
  }
  container.append(row, anchors);
  const tabStop = (point) => {
    if (!record) return;
    buttons.forEach((button, index) => {
      button.tabIndex = index === point - 1 ? 0 : -1;
    });
  };
  const choose = (point) => {
    buttons.forEach((button, index) => {
      button.setAttribute("aria-checked", String(index === point - 1));
    });
    tabStop(point);
    if (record) buttons[point - 1].focus();
    onAnswer(point);
  };
  tabStop(1);
  return {
    focus() {
      (buttons.find((b) => b.getAttribute("aria-checked") === "true") || buttons[0]).focus();
    },
    hint: isTouch() ? t("rate.likert_touch") : t("rate.likert_keys", { points: scale.points }),
    setEnabled(enabled) {
      for (const button of buttons) button.disabled = !enabled;
    },
    reset() {
      for (const button of buttons) button.setAttribute("aria-checked", "false");
      tabStop(1);
    },
    onKey(event) {
      const point = Number(event.key);
      if (Number.isInteger(point) && point >= 1 && point <= scale.points) {
        choose(point);
        return true;
      }
      return false;
    },
  };
}

export function buildSlider(
  container,
  scale,
  onAnswer,
  labelId,
  say = () => {},
  { record = false } = {},
) {
  container.replaceChildren();
  const input = document.createElement("input");
  Object.assign(input, { type: "range", min: scale.min, max: scale.max, step: scale.step });
  input.className = "slider unmoved";
  input.setAttribute("aria-labelledby", labelId);
  const labels = document.createElement("div");
  labels.className = "slider-labels";
  labels.setAttribute("aria-hidden", "true");
  for (const text of scale.labels) {
    const span = document.createElement("span");
    span.textContent = text;
    labels.append(span);
  }
  input.setAttribute("aria-description", scale.labels.join(" – "));
  const readout = document.createElement("output");
  readout.className = "slider-value";
  const confirm = document.createElement("button");
  confirm.type = "button";
  confirm.className = "primary";
  labelWithKey(confirm, t("rate.confirm"));
  container.append(input, labels, readout);
  if (!record) container.append(confirm);
  let moved = false;
  // Whether "Move the slider first" is showing: the first move takes it away again.
  let warned = false;
  const mark = () => {
    moved = true;
    if (warned) say("");
    warned = false;
    input.classList.remove("unmoved");
    readout.textContent = input.value;
    confirm.disabled = false;
    if (record) onAnswer(Number(input.value));
  };
  const answer = () => {
    if (moved || !scale.require_movement) return onAnswer(Number(input.value));
    warned = true;
    say(isTouch() ? t("rate.move_first_touch") : t("rate.move_first"));
  };
  input.addEventListener("input", mark);
  confirm.addEventListener("click", answer);
  const widget = {
    hint: isTouch() ? t("rate.slider_touch") : t("rate.slider_keys"),
    focus() {
      input.focus();
    },
    setEnabled(enabled) {
      input.disabled = !enabled;
      // The button stays pressable before a move, to say why it does nothing yet.
      confirm.disabled = !enabled;
    },
    reset() {
      moved = false;
      input.value = String((scale.min + scale.max) / 2);
      input.classList.add("unmoved");
      readout.textContent = "";
    },
    onKey(event) {
      const rtl = getComputedStyle(input).direction === "rtl";
      const start = moved ? Number(input.value) : (scale.min + scale.max) / 2;
      const value = sliderKeyValue(event, start, scale, rtl);
      if (value !== null) {
        input.value = String(value);
        mark();
        return true;
      }
      if (event.key === "Enter" && !record) {
        answer();
        return true;
      }
      return false;
    },
  };
  widget.reset();
  return widget;
}
