// The rating widgets. Each declares how it is answered with the keyboard; both also work with
// the mouse. A widget calls `onAnswer(value)` once the participant has given a rating.

export function buildLikert(container, scale, onAnswer) {
  container.replaceChildren();
  const row = document.createElement("div");
  row.className = "likert-points";
  for (let point = 1; point <= scale.points; point += 1) {
    const button = document.createElement("button");
    button.type = "button";
    button.className = "likert-point";
    button.dataset.value = String(point);
    const number = document.createElement("span");
    number.className = "point-number";
    number.textContent = String(point);
    button.append(number);
    const anchor = scale.anchors[String(point)];
    if (anchor) {
      const label = document.createElement("span");
      label.className = "point-anchor";
      label.textContent = anchor;
      button.append(label);
    }
    button.addEventListener("click", () => onAnswer(point));
    row.append(button);
  }
  container.append(row);
  return {
    hint: `Press a key from 1 to ${scale.points} (or click)`,
    setEnabled(enabled) {
      for (const button of row.querySelectorAll("button")) button.disabled = !enabled;
    },
    reset() {},
    onKey(event) {
      const point = Number(event.key);
      if (Number.isInteger(point) && point >= 1 && point <= scale.points) {
        onAnswer(point);
        return true;
      }
      return false;
    },
  };
}

export function buildSlider(container, scale, onAnswer) {
  container.replaceChildren();
  const input = document.createElement("input");
  Object.assign(input, { type: "range", min: scale.min, max: scale.max, step: scale.step });
  input.className = "slider unmoved";
  input.setAttribute("aria-label", scale.question);
  const labels = document.createElement("div");
  labels.className = "slider-labels";
  for (const text of scale.labels) {
    const span = document.createElement("span");
    span.textContent = text;
    labels.append(span);
  }
  const readout = document.createElement("output");
  readout.className = "slider-value";
  const confirm = document.createElement("button");
  confirm.type = "button";
  confirm.className = "primary";
  confirm.textContent = "Confirm (Enter)";
  container.append(input, labels, readout, confirm);
  let moved = false;
  const mark = () => {
    moved = true;
    input.classList.remove("unmoved");
    readout.textContent = input.value;
    confirm.disabled = false;
  };
  const answer = () => {
    if (moved || !scale.require_movement) onAnswer(Number(input.value));
  };
  input.addEventListener("input", mark);
  confirm.addEventListener("click", answer);
  const widget = {
    hint: "Move the slider with the arrow keys (Shift for steps of 10), then press Enter",
    setEnabled(enabled) {
      input.disabled = !enabled;
      confirm.disabled = !enabled || (scale.require_movement && !moved);
    },
    reset() {
      moved = false;
      input.value = String((scale.min + scale.max) / 2);
      input.classList.add("unmoved");
      readout.textContent = "";
    },
    onKey(event) {
      const direction = { ArrowRight: 1, ArrowUp: 1, ArrowLeft: -1, ArrowDown: -1 }[event.key];
      if (direction) {
        const step = scale.step * (event.shiftKey ? 10 : 1);
        const value = Number(input.value) + direction * step;
        input.value = String(Math.min(scale.max, Math.max(scale.min, value)));
        mark();
        return true;
      }
      if (event.key === "Enter") {
        answer();
        return true;
      }
      return false;
    },
  };
  widget.reset();
  return widget;
}
