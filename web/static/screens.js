// The page's screens (the `<section id="screen-NAME">` of experiment.html): which one is shown,
// the error and the stopped ("stale") screen, the status line, what is said to screen readers,
// and the texts of the participant's own design version.

// Screens of a running session, where the participant can stop and withdraw.
const WITHDRAWABLE = new Set(["questions", "instructions", "calibration", "interlude", "trial"]);

// The screens of `document`, for `session` (its `state`, `stopped`, `abort` and `outbox`).
export function createScreens(document, session) {
  const $ = (id) => document.getElementById(id);

  function show(screen) {
    for (const section of document.querySelectorAll("main > section")) {
      section.hidden = section.id !== `screen-${screen}`;
    }
    $("withdraw-bar").hidden = !(session.state && !session.stopped && WITHDRAWABLE.has(screen));
    // A new screen starts at its top (its heading, a trial's counter), not where the last one
    // was scrolled to.
    if (document.body.dataset.screen !== screen) document.defaultView?.scrollTo?.(0, 0);
    const primary = document.querySelector(`#screen-${screen} button.primary`);
    if (primary) primary.focus();
    document.body.dataset.screen = screen;
  }

  function fail(message) {
    $("error-text").textContent = message;
    show("error");
  }

  // This page must not go on: it says why and sends nothing more.
  function stop(message) {
    session.stopped = true;
    session.abort?.abort();
    session.outbox?.stop();
    $("status").hidden = true;
    $("stale-text").textContent = message;
    show("stale");
  }

  // Said to screen readers (a polite live region), not shown.
  function announce(text) {
    const region = $("announce");
    region.textContent = "";
    setTimeout(() => {
      region.textContent = text;
    }, 50);
  }

  function status(text) {
    $("status").textContent = text;
    $("status").hidden = !text;
  }

  // The screen on show (also "done" once the end screen has its completion code).
  const current = () => document.body.dataset.screen;

  return { show, fail, stop, announce, status, current };
}

// The settings' and texts' part of the page for another version than the one it was rendered
// with. The *_html texts are the server's Markdown rendering, with any HTML in the design escaped.
export function showVersion(document, config) {
  const $ = (id) => document.getElementById(id);
  const texts = config.texts;
  document.title = texts.title;
  for (const heading of document.querySelectorAll(".study-title")) {
    heading.textContent = texts.title;
  }
  $("consent-text").innerHTML = texts.consent_html;
  $("instructions-text").innerHTML = texts.instructions_html;
  $("keys-text").innerHTML = texts.keys_html;
  $("end-text").innerHTML = texts.end_html;
  $("preview-text").textContent = texts.description;
  for (const video of [$("clip"), $("clip-2")]) {
    Object.assign(video, { width: config.clip_width, height: config.clip_height });
  }
}
