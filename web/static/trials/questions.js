// The questionnaire: the design's items (`questions:`) as one native form, so the keyboard works
// as everywhere (Tab between items, arrows within a group of options, Enter sends). Resolves
// with the answers once the form is sent; the server checks them again.

import { labelWithKey } from "../participant/device.js";
import { t } from "../messages.js";

function field(question, index) {
  const id = `q-${index}`;
  const set = document.createElement("fieldset");
  set.className = "question-item";
  const legend = document.createElement("legend");
  legend.id = `${id}-text`;
  legend.textContent = question.required
    ? question.text
    : `${question.text} ${t("questions.optional")}`;
  set.append(legend);
  const choices =
    question.type === "choice"
      ? question.options.map((option) => [option.value, option.label])
      : question.type === "likert"
        ? Array.from({ length: question.points }, (_, i) => {
            const anchor = question.anchors[String(i + 1)];
            return [String(i + 1), anchor ? `${i + 1} (${anchor})` : String(i + 1)];
          })
        : null;
  if (choices) {
    const group = document.createElement("div");
    group.className = question.type === "likert" ? "question-likert" : "question-choices";
    for (const [value, label] of choices) {
      const wrap = document.createElement("label");
      const input = document.createElement("input");
      Object.assign(input, {
        type: "radio",
        name: question.name,
        value,
        required: question.required,
      });
      wrap.append(input, document.createTextNode(` ${label}`));
      group.append(wrap);
    }
    set.append(group);
    return set;
  }
  const input = document.createElement("input");
  input.name = question.name;
  input.setAttribute("aria-labelledby", legend.id);
  input.required = question.required;
  if (question.type === "number") {
    Object.assign(input, { type: "number", min: question.min, max: question.max, step: 1 });
    input.inputMode = "numeric";
  } else {
    Object.assign(input, { type: "text", maxLength: question.max_length, autocomplete: "off" });
  }
  set.append(input);
  return set;
}

// The form for `questions`; `send(answers)` stores them and throws with the server's reason.
export function ask(container, questions, send) {
  return new Promise((resolve) => {
    const form = document.createElement("form");
    form.noValidate = false;
    questions.forEach((question, index) => form.append(field(question, index)));
    const problem = document.createElement("p");
    problem.className = "notice";
    problem.setAttribute("role", "alert");
    const submit = document.createElement("button");
    submit.type = "submit";
    submit.className = "primary";
    labelWithKey(submit, t("questions.continue"));
    form.append(problem, submit);
    container.replaceChildren(form);
    form.querySelector("input")?.focus();
    form.addEventListener("submit", async (event) => {
      event.preventDefault();
      const data = new FormData(form);
      const answers = {};
      for (const question of questions) {
        const value = data.get(question.name);
        const given = value === null || String(value).trim() === "" ? null : String(value);
        answers[question.name] =
          given !== null && (question.type === "number" || question.type === "likert")
            ? Number(given)
            : given;
      }
      submit.disabled = true;
      try {
        await send(answers);
      } catch (error) {
        problem.textContent = error.message;
        submit.disabled = false;
        return;
      }
      resolve(answers);
    });
  });
}

// The questionnaire items of one moment ("before" the instructions, "after" the last trial)
// that the session has not answered yet (a reload asks only the rest), on the questions screen.
export async function askQuestions(session, when) {
  const items = (session.config.questions || []).filter((question) => question.when === when);
  if (!items.length) return;
  const url = `/api/participants/${session.state.token}/answers`;
  const { answered } = await session.api(url);
  const due = items.filter((question) => !answered.includes(question.name));
  if (!due.length) return;
  session.screens.show("questions");
  await ask(session.$("questions-form"), due, (answers) =>
    session.api(url, { method: "POST", body: JSON.stringify({ answers }) }),
  );
}
