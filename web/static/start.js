// The way into a session: the panel's preview, a device the design leaves out, a resumed session
// (this browser has its token), a study a newcomer cannot start now, consent (or its refusal),
// the questions asked before, the screen calibration and the instructions, up to the first trial
// (timeline.js).

import { calibrate } from "./trials/calibration.js";
import { deviceClass, deviceLeftOut, isTouch, touchKeys } from "./participant/device.js";
import { browserId, resumeSecret } from "./participant/identity.js";
import { t } from "./messages.js";
import { panelReturn } from "./participant/panel.js";
import { askQuestions } from "./trials/questions.js";
import { finish, runTrialAt, settle } from "./timeline.js";

export async function start(session) {
  const { config, panel, screens } = session;
  // The stylesheet words the page for the device (no key hints on a touch screen).
  session.document.body.dataset.device = deviceClass(session.window);
  if (config.preview && panel[config.preview.param] === config.preview.value) {
    return screens.show("preview"); // the panel's task is not accepted yet: describe it, start nothing
  }
  if (!config.devices.includes(deviceClass(session.window))) return deviceLeftOut(session);
  if (isTouch(session.window)) session.$("keys-text").textContent = touchKeys(config);
  const token = session.store.get(`token.${session.clientId()}`);
  if (token) {
    try {
      await session.useState(await session.api(`/api/participants/${token}`));
      return resume(session);
    } catch (error) {
      if (error.status !== 404) return screens.fail(t("error.resume", { message: error.message }));
      session.store.remove(`token.${session.clientId()}`);
    }
  }
  if (config.entry) return cannotStart(session, config.entry);
  // The texts are in the page (the embedded config holds the rest): no consent text, no consent.
  screens.show(session.$("consent-text").textContent.trim() ? "consent" : "instructions");
}

// Paused, closed, or a panel's link without its id (the server's `entry`): said on this first
// screen, instead of a consent that would be refused after "I agree".
function cannotStart(session, { problem, panel, param }) {
  session.$("closed-text").textContent = t(`entry.${problem}`, { panel, param });
  session.screens.show("closed");
}

async function resume(session) {
  if (!(await settle(session))) return;
  const index = session.nextIndex();
  if (index === null) return finish(session);
  if (session.config.calibration && !session.state.calibration) return calibrateScreen(session);
  await askQuestions(session, "before");
  session.recordEvent("resumed", { at_trial: index });
  runTrialAt(session, index);
}

// Start the session (or resume the one this client has: it may be on an older version).
export async function agree(session) {
  const button = session.$("consent-agree");
  button.disabled = true;
  try {
    const started = await session.api(`/api/e/${session.config.slug}/participants`, {
      method: "POST",
      body: JSON.stringify({
        client_id: browserId(session.storage),
        panel: session.panel,
        resume_secret: resumeSecret(session.storage),
        pilot: session.urlParams.has("pilot"),
        device_class: deviceClass(session.window),
      }),
    });
    await session.useState(started, { started: true });
  } catch (error) {
    button.disabled = false;
    if (error.status === 403) {
      session.$("closed-text").textContent = error.message;
      return session.screens.show("closed");
    }
    return session.screens.fail(t("error.start", { message: error.message }));
  }
  if (!(await settle(session))) return;
  if (session.nextIndex() === null) return finish(session);
  if (session.config.calibration && !session.state.calibration) return calibrateScreen(session);
  await toInstructions(session);
}

// "I do not agree": nothing was started, nothing is stored.
export function decline(session) {
  session.screens.show("declined");
  panelReturn(session, "declined", true);
}

async function toInstructions(session) {
  await askQuestions(session, "before");
  session.screens.show("instructions");
}

async function calibrateScreen(session) {
  session.screens.show("calibration");
  const body = await calibrate(session.$("screen-calibration"));
  try {
    await session.api(`/api/participants/${session.state.token}/calibration`, {
      method: "POST",
      body: JSON.stringify(body),
    });
  } catch (error) {
    return session.screens.fail(t("error.calibration", { message: error.message }));
  }
  session.state.calibration = body;
  await toInstructions(session);
}

// "Start" on the instructions: the first trial due (a design without consent starts the session
// here).
export async function beginTrials(session) {
  if (!session.state) {
    await agree(session);
    if (session.screen !== "instructions") return;
  }
  const index = session.nextIndex();
  if (index === null) return finish(session);
  runTrialAt(session, index);
}
