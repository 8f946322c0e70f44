// A small stand-in for the browser's DOM, enough for the page's modules: elements with ids,
// classes, `hidden`, `textContent`, `dataset`, listeners and `querySelector(All)` for simple
// selectors (`tag#id.class`, joined by descendant spaces or `>`); a document; and the page of
// experiment.html, its screens and the parts the session's code touches.

class ClassList {
  constructor(element) {
    this.element = element;
  }

  get names() {
    return this.element.className.split(/\s+/).filter(Boolean);
  }

  contains(name) {
    return this.names.includes(name);
  }

  add(...names) {
    this.element.className = [...new Set([...this.names, ...names])].join(" ");
  }

  remove(...names) {
    this.element.className = this.names.filter((name) => !names.includes(name)).join(" ");
  }

  toggle(name, on = !this.contains(name)) {
    if (on) this.add(name);
    else this.remove(name);
    return on;
  }
}

export class FakeElement {
  constructor(document, tagName, { id = "", className = "", hidden = false } = {}) {
    Object.assign(this, { ownerDocument: document, tagName: tagName.toUpperCase(), id });
    Object.assign(this, { className, hidden, children: [], parentElement: null });
    this.textContent = "";
    this.innerHTML = "";
    this.disabled = false;
    this.dataset = {};
    this.style = {};
    this.classList = new ClassList(this);
    this.listeners = [];
  }

  append(...children) {
    for (const child of children) {
      child.parentElement = this;
      this.children.push(child);
    }
  }

  addEventListener(type, listener) {
    this.listeners.push([type, listener]);
  }

  removeEventListener(type, listener) {
    this.listeners = this.listeners.filter(([t, l]) => t !== type || l !== listener);
  }

  dispatchEvent(event) {
    for (const [type, listener] of [...this.listeners]) {
      if (type === event.type) listener(event);
    }
  }

  click() {
    if (!this.disabled) this.dispatchEvent({ type: "click", target: this });
  }

  focus() {
    this.ownerDocument.activeElement = this;
  }

  blur() {
    if (this.ownerDocument.activeElement === this) this.ownerDocument.activeElement = null;
  }

  *descendants() {
    for (const child of this.children) {
      yield child;
      yield* child.descendants();
    }
  }

  querySelectorAll(selector) {
    const steps = parse(selector);
    return [...this.descendants()].filter((element) => matches(element, steps, this));
  }

  querySelector(selector) {
    return this.querySelectorAll(selector)[0] ?? null;
  }
}

// "main > section.x #y" → [{combinator: null, tag: "main"}, {combinator: ">", tag: "section",
// classes: ["x"]}, {combinator: " ", id: "y"}]
function parse(selector) {
  const steps = [];
  let combinator = null;
  for (const token of selector
    .trim()
    .split(/\s*(>)\s*|\s+/)
    .filter(Boolean)) {
    if (token === ">") {
      combinator = ">";
      continue;
    }
    const [, tag = "", rest = ""] = token.match(/^([a-z0-9]*)(.*)$/i);
    const id = rest.match(/#([\w-]+)/)?.[1] ?? null;
    const classes = [...rest.matchAll(/\.([\w-]+)/g)].map((match) => match[1]);
    steps.push({ combinator: steps.length ? (combinator ?? " ") : null, tag, id, classes });
    combinator = null;
  }
  return steps;
}

function matchesOne(element, { tag, id, classes }) {
  if (tag && element.tagName !== tag.toUpperCase()) return false;
  if (id && element.id !== id) return false;
  return classes.every((name) => element.classList.contains(name));
}

function matches(element, steps, root, last = steps.length - 1) {
  if (!matchesOne(element, steps[last])) return false;
  if (last === 0) return true;
  let parent = element.parentElement;
  if (steps[last].combinator === ">")
    return parent !== root && matches(parent, steps, root, last - 1);
  for (; parent && parent !== root; parent = parent.parentElement) {
    if (matches(parent, steps, root, last - 1)) return true;
  }
  return false;
}

export class FakeDocument {
  constructor() {
    this.documentElement = new FakeElement(this, "html");
    this.body = new FakeElement(this, "body");
    this.documentElement.append(this.body);
    this.title = "";
    this.hidden = false;
    this.defaultView = null; // the window (its matchMedia tells a touch screen)
    this.activeElement = null;
    this.listeners = [];
  }

  createElement(tag) {
    return new FakeElement(this, tag);
  }

  getElementById(id) {
    return [...this.documentElement.descendants()].find((element) => element.id === id) ?? null;
  }

  querySelectorAll(selector) {
    return this.documentElement.querySelectorAll(selector);
  }

  querySelector(selector) {
    return this.documentElement.querySelector(selector);
  }

  addEventListener(type, listener) {
    this.listeners.push([type, listener]);
  }

  removeEventListener(type, listener) {
    this.listeners = this.listeners.filter(([t, l]) => t !== type || l !== listener);
  }

  dispatchEvent(event) {
    for (const [type, listener] of [...this.listeners]) {
      if (type === event.type) listener(event);
    }
  }
}

// The screens of experiment.html, each with the parts the page's code reads or writes:
// "tag#id.class" (tag defaults to p).
const SCREENS = {
  loading: [],
  consent: [
    "h1.study-title",
    "div#consent-text",
    "button#consent-agree.primary",
    "button#consent-decline",
  ],
  device: ["p#device-text"],
  declined: ["p.panel-return"],
  withdraw: ["button#withdraw-cancel.primary", "button#withdraw-confirm.danger"],
  withdrawn: ["p#withdrawn-text", "p.panel-return"],
  calibration: ["div#card.card", "button#calibration-done.primary"],
  questions: ["div#questions-form"],
  instructions: ["div#instructions-text", "p#keys-text", "button#instructions-start.primary"],
  interlude: ["button#interlude-continue.primary"],
  trial: [
    "p#progress",
    "div#stage.stage",
    "video#clip",
    "video#clip-2.choice-part",
    "span#clip-label-1.clip-label.choice-part.off",
    "span#clip-label-2.clip-label.choice-part.off",
    "p#prompt",
    "p#notice",
    "div#rating.rating.disabled",
    "div#choice.choice-answer.choice-part.disabled",
  ],
  end: [
    ...["div#end-text", "p#sending", "div#completion", "p#code-line", "strong#completion-code"],
    ...["p#code-link", "p#held"],
  ],
  preview: ["h1.study-title", "p#preview-text"],
  closed: ["p#closed-text"],
  stale: ["p#stale-text"],
  error: ["p#error-text"],
};
const HIDDEN = new Set(["notice", "completion", "code-panel", "held"]);

function element(document, spec) {
  const [, tag = "p", id = "", classes = ""] = spec.match(/^([a-z0-9]*)(?:#([\w-]+))?(.*)$/);
  const className = classes.split(".").filter(Boolean).join(" ");
  const hidden = HIDDEN.has(id) || className === "panel-return";
  return new FakeElement(document, tag || "p", { id, className, hidden });
}

// The participant's page: <main> with its screens (all hidden but "loading"), the status line,
// the live region and the withdraw bar.
export function fakePage() {
  const document = new FakeDocument();
  const main = new FakeElement(document, "main", { className: "page" });
  document.body.append(main);
  for (const [name, parts] of Object.entries(SCREENS)) {
    const section = new FakeElement(document, "section", { id: `screen-${name}` });
    section.hidden = name !== "loading";
    section.append(...parts.map((spec) => element(document, spec)));
    main.append(section);
  }
  main.querySelector("#screen-end").append(element(document, "p#code-panel"));
  const bar = new FakeElement(document, "footer", { id: "withdraw-bar", hidden: true });
  bar.append(element(document, "button#withdraw-open.link"));
  main.append(element(document, "p#status.status"), element(document, "p#announce"), bar);
  document.getElementById("status").hidden = true;
  return document;
}

// The visible screen's name.
export const shown = (document) =>
  document
    .querySelectorAll("main > section")
    .find((section) => !section.hidden)
    ?.id.slice(7);
