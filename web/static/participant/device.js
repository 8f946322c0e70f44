// What kind of device the page runs on: "touch" when the main pointer is a finger (phones,
// tablets), else "desktop". The wording follows it ("Tap" or "Press"), and a design's
// `devices:` may admit only one kind.

import { t } from "../messages.js";

export const deviceClass = (window = globalThis.window) =>
  window.matchMedia("(pointer: coarse)").matches ? "touch" : "desktop";

export const isTouch = (window = globalThis.window) => deviceClass(window) === "touch";

// `button` reads `text` and, after it, the key that presses it ("(Enter)"); the stylesheet hides
// that hint on a touch device (body[data-device], which `start` sets from `deviceClass`), as the
// page's own buttons do (experiment.html).
export function labelWithKey(button, text, key = "Enter") {
  const hint = button.ownerDocument.createElement("span");
  hint.className = "key-hint";
  hint.textContent = ` (${t(`key.${key}`)})`;
  button.replaceChildren(text, hint);
}

// A device the design leaves out: say so, and have the visit counted (its device and the
// reason, nobody's id). Nothing is started.
export async function deviceLeftOut({ config, document, window, fetch, screens }) {
  const wanted = config.devices.map((kind) => t(`device.${kind}`)).join(t("device.or"));
  document.getElementById("device-text").textContent = t("device.body", { wanted });
  screens.show("device");
  try {
    await fetch(`/api/e/${config.slug}/device-refusals`, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ device_class: deviceClass(window) }),
    });
  } catch {
    // not counted: the page has said what it must
  }
}

// How a trial is played and answered, with a finger.
export function touchKeys(config) {
  const practice = config.practice_trials;
  const first = practice ? `${t("keys.practice", { count: practice })} ` : "";
  const auto = !config.playback.self_initiated;
  if (config.trial === "choice") {
    return `${first}${t(auto ? "keys.touch_choice_auto" : "keys.touch_choice_play")}`;
  }
  const play = auto ? t("keys.auto_play") : t("keys.touch_play");
  const rate = config.scales
    ? t("keys.touch_scales")
    : config.scale.type === "likert"
      ? t("keys.touch_likert")
      : t("keys.touch_slider");
  return `${first}${play} ${rate}`;
}
