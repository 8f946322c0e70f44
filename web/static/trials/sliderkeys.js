// The slider's keys, as WAI-ARIA's slider pattern lists them: the arrows move one step (with
// Shift, as Page Up / Page Down, a big step of ten), Home goes to the minimum and End to the
// maximum. In a right-to-left page the minimum is on the right, so the sideways arrows swap.

export const BIG_STEP = 10;

// The value `event` moves the slider to from `value` (clamped to the scale), or null for a key
// the slider does not take.
export function sliderKeyValue(event, value, { min, max, step }, rtl = false) {
  const big = step * BIG_STEP;
  const sideways = rtl ? -1 : 1;
  const moves = {
    ArrowRight: sideways * (event.shiftKey ? big : step),
    ArrowLeft: -sideways * (event.shiftKey ? big : step),
    ArrowUp: event.shiftKey ? big : step,
    ArrowDown: -(event.shiftKey ? big : step),
    PageUp: big,
    PageDown: -big,
  };
  if (event.key === "Home") return min;
  if (event.key === "End") return max;
  if (!(event.key in moves)) return null;
  return Math.min(max, Math.max(min, value + moves[event.key]));
}
