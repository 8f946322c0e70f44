"""The part of `analysis.R` that applies the design's exclusion rules again, from the data.

The analysis leaves out the participants of `analysis/exclusions.csv` (what perceptlab's report
left out). This part recomputes that list from the bundle's own files, by the rules of
`review/exclusions.py` in their order (an unfinished session, failed catch trials, a rating
before the clip's end, a fast median rt, one rating throughout, a device seen before; the
experimenter's include or exclude decides over them), prints it as `EXCLUDED<TAB>participant
<TAB>reason` lines, and warns when it differs from the file, so a reader sees that the
exclusions follow from the declared rules and the recorded decisions.
"""

from __future__ import annotations

from typing import Any

EXCLUSIONS_R = r"""
# ---- the exclusion rules, applied again to the data ---------------------------------------
people <- read.csv(file.path(ROOT, PARTICIPANTS), colClasses = "character", na.strings = "")
rows <- read.csv(file.path(ROOT, RESPONSES), colClasses = "character", na.strings = "")
empty <- function(v) is.na(v) | v == ""
seen_devices <- character(0)
recomputed <- data.frame(participant = character(0), reason = character(0))
for (who in people$participant[order(as.numeric(people$participant))]) {
  person <- people[people$participant == who, ]
  own <- rows[rows$participant == who, ]
  main <- own[own$practice != "true" & own$catch != "true", ]
  reasons <- character(0)
  if (isTRUE(RULES$completed_only) && empty(person$completed_at))
    reasons <- c(reasons, "session not completed")
  if (!is.null(RULES$max_failed_catch)) {
    caught <- own[own$catch == "true", ]
    keys <- paste(caught$version, caught$stimulus)
    known <- keys %in% names(CATCH)
    answer <- vapply(keys[known], function(k) CATCH[[k]][1], numeric(1))
    tolerance <- vapply(keys[known], function(k) CATCH[[k]][2], numeric(1))
    failed <- sum(abs(as.numeric(caught$response[known]) - answer) > tolerance)
    if (failed > RULES$max_failed_catch)
      reasons <- c(reasons, sprintf("failed %d catch trial(s)", failed))
  }
  if (isTRUE(RULES$require_played) && any(empty(main$rating_enabled_at)))
    reasons <- c(reasons, "rated a clip that had not played to its end")
  if (!is.null(RULES$min_median_rt_ms) && nrow(main)) {
    m <- median(as.numeric(main$rt_ms))
    if (m < RULES$min_median_rt_ms) reasons <- c(reasons,
      sprintf("median rt %.0f ms is below %.0f ms", m, RULES$min_median_rt_ms))
  }
  if (isTRUE(RULES$zero_variance) && nrow(main) > 1 && length(unique(main$response)) == 1)
    reasons <- c(reasons, "the same rating on every trial")
  if (isTRUE(RULES$same_device) && !empty(person$device)) {
    if (!person$device %in% names(seen_devices)) seen_devices[person$device] <- who
    if (seen_devices[[person$device]] != who)
      reasons <- c(reasons, paste("same device as participant", seen_devices[[person$device]]))
  }
  decision <- person$decision
  if (!empty(decision) && decision == "include") reasons <- character(0)
  if (!empty(decision) && decision == "exclude")
    reasons <- paste("excluded by the experimenter:", person$decision_reason)
  if (length(reasons))
    recomputed[nrow(recomputed) + 1, ] <- c(who, paste(reasons, collapse = "; "))
}
for (i in seq_len(nrow(recomputed)))
  cat("EXCLUDED\t", recomputed$participant[i], "\t", recomputed$reason[i], "\n", sep = "")
listed <- read.csv(file.path(ROOT, EXCLUSIONS), colClasses = "character")
if (!identical(paste(listed$participant, listed$reason), paste(recomputed$participant,
                                                                recomputed$reason)))
  warning("the rules applied to these data exclude others than analysis/exclusions.csv lists")
rm(rows)
"""


def exclusion_settings(participants: str, versions: list[tuple[int, Any]]) -> dict[str, Any]:
    """The R part's settings: the participants table's path, the newest design's rules and
    every version's catch answers (`CATCH`: "version stimulus" -> answer and tolerance);
    `versions`: (number, design), oldest first."""
    from perceptlab.server.design.schema import Exclusions

    newest = versions[-1][1]
    rules = newest.analysis.exclusions if newest.analysis else Exclusions()
    catch = {
        f"{number} {trial.id}": [float(trial.answer), float(trial.tolerance)]
        for number, design in versions
        for trial in design.catch_trials
    }
    return {"PARTICIPANTS": participants, "RULES": rules.model_dump(), "CATCH": catch}
