// Several scales rating one clip in one trial (`scales:` in the design). Each scale is a labelled
// group (its question names it) holding the scale's own widget from `rating.js`, which here
// records its value instead of answering. Keys go to the scale that has the focus (digits to a
// Likert row, arrows to a slider; Tab moves between them); Enter, or the button, gives the
// answer once every scale has a value, and otherwise says which are missing.

import { isTouch, labelWithKey } from "../participant/device.js";
import { t } from "../messages.js";
import { buildLikert, buildSlider } from "./rating.js";

// `onAnswer(values)` gets {name: value} for every scale, in the design's order.
export function buildScales(container, scales, onAnswer, say = () => {}) {
  container.replaceChildren();
  const values = {};
  const parts = scales.map((scale, index) => {
    const group = document.createElement("div");
    group.className = "scale-group";
    group.dataset.scale = scale.name;
    group.setAttribute("role", "group");
    const question = document.createElement("p");
    question.className = "question";
    question.id = `scale-question-${index}`;
    question.textContent = scale.question;
    group.setAttribute("aria-labelledby", question.id);
    const holder = document.createElement("div");
    group.append(question, holder);
    container.append(group);
    const build = scale.type === "likert" ? buildLikert : buildSlider;
    const record = (value) => {
      values[scale.name] = value;
      say("");
    };
    const widget = build(holder, scale, record, question.id, say, { record: true });
    return { scale, group, widget };
  });
  const submit = document.createElement("button");
  submit.type = "button";
  submit.className = "primary scales-submit";
  labelWithKey(submit, t("rate.confirm"));
  container.append(submit);

  const answer = () => {
    const missing = scales.filter((scale) => !(scale.name in values));
    if (missing.length) {
      say(t("rate.scales_missing", { names: missing.map((scale) => scale.question).join(" · ") }));
      return;
    }
    onAnswer(Object.fromEntries(scales.map((scale) => [scale.name, values[scale.name]])));
  };
  submit.addEventListener("click", answer);

  return {
    hint: isTouch() ? t("rate.scales_touch") : t("rate.scales_keys"),
    setEnabled(enabled) {
      for (const { widget } of parts) widget.setEnabled(enabled);
      submit.disabled = !enabled;
    },
    reset() {
      for (const { scale, widget } of parts) {
        widget.reset();
        delete values[scale.name];
        // A slider that needs no move is answered by where it starts.
        if (scale.type === "slider" && !scale.require_movement) {
          values[scale.name] = (scale.min + scale.max) / 2;
        }
      }
    },
    // Bring the keyboard to the first scale once rating opens, so Tab goes on to the next.
    focus() {
      parts[0].widget.focus();
    },
    onKey(event) {
      if (event.key === "Enter") {
        answer();
        return true;
      }
      if (event.key === "Tab") return false;
      const focused = parts.find(({ group }) => group.contains(document.activeElement));
      if (focused) return focused.widget.onKey(event);
      return parts.some(({ widget }) => widget.onKey(event));
    },
  };
}
