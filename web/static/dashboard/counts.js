// The figures of a study read off its rows (the roster's reply), so the sentence above the
// tables, the overview and the pictures say what the table says, at the same poll.

export const counted = (rows) => rows.filter((row) => !row.pilot);

/** A quality rule held the code back and no *include* decision released it. */
export const isHeld = (row) => Boolean(row.held) && row.decision !== "include";

export const left = (row) => row.status === "dropped" || Boolean(row.withdrawn_at);

export function counts(rows) {
  const mine = counted(rows);
  const of = (test) => mine.filter(test).length;
  return {
    started: mine.length,
    completed: of((row) => row.status === "completed"),
    in_progress: of((row) => row.status === "in_progress" && !row.withdrawn_at),
    dropped: of((row) => row.status === "dropped"),
    excluded: of((row) => row.excluded),
    held: of(isHeld),
    pilots: rows.length - mine.length,
  };
}

/** The latest moment anything happened in a study (ISO), or null. */
export function lastActivity(rows) {
  const times = rows.flatMap((row) =>
    [row.started_at, row.last_seen_at, row.completed_at, row.withdrawn_at].filter(Boolean),
  );
  return times.length ? times.reduce((a, b) => (Date.parse(a) > Date.parse(b) ? a : b)) : null;
}

const key = (between) => JSON.stringify(Object.entries(between).sort());

/** Completed sessions per between cell, the design's cells first, with their quota. */
export function cells(rows, declared) {
  const found = new Map(declared.map((c) => [key(c.between), { ...c, completed: 0 }]));
  for (const row of counted(rows)) {
    if (!found.has(key(row.between)))
      found.set(key(row.between), { between: row.between, quota: null, completed: 0 });
    if (row.status === "completed") found.get(key(row.between)).completed += 1;
  }
  return [...found.values()];
}
