// The way back to the crowdsourcing panel: after the session (a redirect, or MTurk's
// ExternalQuestion form POST, both as the server's completion reply says), and for someone who
// declines or withdraws (the panel's wording, or Prolific's no-consent code).

import { t } from "../messages.js";

// Where someone who declines goes: the config's `no_consent_url` (Prolific's completion URL with
// the design's no-consent code), null when the design has none.
// The server makes the URL (server/panels/protocols.py); the page never writes a panel's URL.
export function noConsentUrl(config) {
  return config.no_consent_url ?? null;
}

// The panel's way back on `screen` for someone who declines (`declined`) or withdraws: with a
// no-consent code the page goes back to the panel with it.
export function panelReturn({ document, window, config }, screen, declined) {
  const line = document.querySelector(`#screen-${screen} .panel-return`);
  const url = declined ? noConsentUrl(config) : null;
  if (url) {
    line.textContent = t("return.prolific_code");
    line.hidden = false;
    window.location.assign(url);
    return;
  }
  if (config.recruitment !== "link") {
    line.textContent = t(`return.${config.recruitment}`);
    line.hidden = false;
  }
}

// Back to the panel once the session is complete: a redirect (Prolific, custom) or the
// ExternalQuestion form POST, as the server's reply `done` says.
export function leave({ document, window }, done) {
  if (done.redirect_url) {
    window.location.assign(done.redirect_url);
  } else if (done.submit_url) {
    const form = document.createElement("form");
    form.method = "POST";
    form.action = done.submit_url;
    for (const [name, value] of Object.entries(done.submit_fields)) {
      const input = document.createElement("input");
      Object.assign(input, { type: "hidden", name, value });
      form.append(input);
    }
    document.body.append(form);
    form.submit();
  }
}
