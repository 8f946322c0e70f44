// Adaptive sessions: the server creates each trial only once the answer before it is stored (the
// procedure chooses the next value x from it), so after an answer the page waits until the outbox
// has it acknowledged, then reads the session again. The reply lists the next trial (the server
// answers once that trial's clips exist, or asks to retry: `api` does), or none: every procedure
// has stopped and the session is done.

// The session as the server has it once every answer this page gave is stored, or null when the
// outbox stopped on a refused answer (the page's answerRefused() takes over) or for good.
export async function settled(session, read) {
  session.settling = true;
  try {
    await session.outbox.release();
    if (session.stopped || session.outbox.refused) return null;
    return await read(`/api/participants/${session.state.token}`);
  } finally {
    session.settling = false;
  }
}

// "Trial n of at most N": the session's length is known only as a maximum (`max_trials`, every
// trial of the session, practice included; the practice trials are counted apart).
export function progressValues(trial, state) {
  const practice = state.trials.filter((each) => each.practice).length;
  return { n: trial.index - practice + 1, of: Math.max(state.max_trials - practice, 1) };
}
