// Screen calibration: the participant resizes a drawn card with the arrow keys (Shift for steps of
// 10 px) until it is as wide as a real one held against the screen. A card of ISO/IEC 7810 ID-1
// size (a credit card) is 85.60 mm wide, so its width on the screen gives the pixels per cm.

export const CARD_CM = 8.56;
const NOMINAL_WIDTH = 324; // 8.56 cm at the nominal 96 CSS px per inch
const STEPS = { ArrowRight: 1, ArrowUp: 1, ArrowLeft: -1, ArrowDown: -1 };

// Resolves to the screen as measured (the body of POST .../calibration) when the participant
// presses the display's "done" button (Enter presses it: the page's primary button).
export function calibrate(display, { width = NOMINAL_WIDTH } = {}) {
  const card = display.querySelector(".card");
  const done = display.querySelector("button.primary");
  let current = width;
  const draw = () => card.style.setProperty("--card-width", `${current}px`);
  draw();
  return new Promise((resolve) => {
    const onKey = (event) => {
      const step = STEPS[event.key];
      if (!step || event.repeat) return;
      event.preventDefault();
      current = Math.min(2000, Math.max(100, current + step * (event.shiftKey ? 10 : 1)));
      draw();
    };
    const onDone = () => {
      document.removeEventListener("keydown", onKey);
      done.removeEventListener("click", onDone);
      resolve({
        px_per_cm: current / CARD_CM,
        screen_width: window.screen.width,
        screen_height: window.screen.height,
        device_pixel_ratio: window.devicePixelRatio,
        browser: navigator.userAgent,
      });
    };
    document.addEventListener("keydown", onKey);
    done.addEventListener("click", onDone);
  });
}
