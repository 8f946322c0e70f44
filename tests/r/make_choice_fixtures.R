# Reference values for tests/analysis/choice/test_choice_proportions.py: exact binomial tests and Clopper-Pearson
# intervals (binom.test), Holm and Bonferroni adjustments (p.adjust), and Bradley-Terry scale
# values as a logistic regression without intercept on the difference design matrix
# (glm(cbind(wins, losses) ~ 0 + X, family = binomial); Agresti, Categorical Data Analysis,
# 3rd ed., the Bradley-Terry model), with the likelihood-ratio test of equal scale values from
# the deviances.
#
# Run from the repository root:   Rscript tests/r/make_choice_fixtures.R
# (Debian packages: r-base-core r-cran-jsonlite). It writes the data set it analyses,
# tests/fixtures/choice_trials.csv (2AFC trials as the export has them), and
# tests/fixtures/choice_fixtures.json.
suppressPackageStartupMessages(library(jsonlite))
out_dir <- "tests/fixtures"
invisible(Sys.setlocale("LC_COLLATE", "C"))  # byte order, as the Python side sorts strings

# --- data: 6 participants x 6 pairs of 4 stimuli (profile x duration) x both orders twice ----
set.seed(16)
stimuli <- c("model-9", "model-11", "SL-9", "SL-11")
profile <- c("model", "model", "SL", "SL")
duration <- c("9", "11", "9", "11")
worth <- c(1.6, 0.9, 1.0, 0.5)  # true Bradley-Terry worths the choices are drawn from
pairs <- combn(4, 2)
rows <- list()
for (p in sprintf("p%02d", 1:6)) {
  trial <- 0
  for (rep in 1:2) for (j in seq_len(ncol(pairs))) for (ord in c("ab", "ba")) {
    a <- pairs[1, j]; b <- pairs[2, j]
    shown <- if (ord == "ab") c(a, b) else c(b, a)
    a_wins <- runif(1) < worth[a] / (worth[a] + worth[b])
    win <- if (a_wins) a else b
    lose <- if (a_wins) b else a
    trial <- trial + 1
    same_duration <- duration[a] == duration[b]
    same_profile <- profile[a] == profile[b]
    rows[[length(rows) + 1]] <- data.frame(
      participant = p, trial = trial, trial_type = "choice",
      first = stimuli[shown[1]], second = stimuli[shown[2]],
      chosen = stimuli[win], unchosen = stimuli[lose], order = ord,
      response = if (win == shown[1]) 1L else 2L,
      profile = if (same_profile) profile[a] else NA,
      duration = if (same_duration) duration[a] else NA,
      # pairs with `compare: profile`: the compared factor's levels (same duration only)
      chosen_level = if (same_duration) profile[win] else NA,
      unchosen_level = if (same_duration) profile[lose] else NA,
      stringsAsFactors = FALSE)
  }
}
trials <- do.call(rbind, rows)
write.csv(trials, file.path(out_dir, "choice_trials.csv"), row.names = FALSE, na = "")

# --- pair proportions: pairs as unordered sets, alternatives named in byte order ------------
sorted2 <- function(a, b) ifelse(a < b, paste(a, b, sep = "\t"), paste(b, a, sep = "\t"))
trials$pair <- sorted2(trials$chosen, trials$unchosen)
pair_rows <- lapply(sort(unique(trials$pair)), function(key) {
  d <- trials[trials$pair == key, ]
  ab <- strsplit(key, "\t")[[1]]
  k <- sum(d$chosen == ab[1]); n <- nrow(d)
  bt <- binom.test(k, n, p = 0.5)  # exact two-sided test, Clopper-Pearson interval
  list(alternative_a = ab[1], alternative_b = ab[2], n = n, k = k, proportion = k / n,
       p = bt$p.value, ci_low = bt$conf.int[1], ci_high = bt$conf.int[2],
       call = sprintf("binom.test(%d, %d, p = 0.5)", k, n))
})
p_raw <- sapply(pair_rows, `[[`, "p")
holm <- p.adjust(p_raw, "holm"); bonf <- p.adjust(p_raw, "bonferroni")
for (i in seq_along(pair_rows)) {
  pair_rows[[i]]$p_holm <- holm[i]; pair_rows[[i]]$p_bonferroni <- bonf[i]
}
ci90 <- binom.test(pair_rows[[1]]$k, pair_rows[[1]]$n, conf.level = 0.90)$conf.int

# --- order bias: choices of the first-shown alternative -----------------------------------
k_first <- sum(trials$response == 1); n_all <- nrow(trials)
ob <- binom.test(k_first, n_all, p = 0.5)

# --- Bradley-Terry: glm on the per-pair win counts, first item (byte order) the reference --
bt_fit <- function(winner, loser) {
  items <- sort(unique(c(winner, loser)))
  key <- sorted2(winner, loser)
  keys <- sort(unique(key))
  ij <- do.call(rbind, strsplit(keys, "\t"))
  wins <- sapply(seq_along(keys), function(r) sum(key == keys[r] & winner == ij[r, 1]))
  n <- sapply(keys, function(k) sum(key == k))
  X <- matrix(0, length(keys), length(items), dimnames = list(NULL, items))
  X[cbind(seq_along(keys), match(ij[, 1], items))] <- 1
  X[cbind(seq_along(keys), match(ij[, 2], items))] <- -1
  X <- X[, -1, drop = FALSE]  # the first item is the reference: scale 0
  # converged far beyond the default epsilon (1e-8), so the SEs are those at the optimum
  fit <- glm(cbind(wins, n - wins) ~ 0 + X, family = binomial,
             control = glm.control(epsilon = 1e-14, maxit = 100))
  co <- summary(fit)$coefficients
  list(items = items, scale = c(0, unname(co[, 1])), se = c(NA, unname(co[, 2])),
       deviance = fit$deviance, df_residual = fit$df.residual,
       null_deviance = fit$null.deviance, df_null = fit$df.null,
       lr = fit$null.deviance - fit$deviance,
       lr_p = pchisq(fit$null.deviance - fit$deviance, fit$df.null - fit$df.residual,
                     lower.tail = FALSE),
       call = paste("glm(cbind(wins, n - wins) ~ 0 + X, family = binomial,",
                    "control = glm.control(epsilon = 1e-14))"))
}
bt_stimuli <- bt_fit(trials$chosen, trials$unchosen)
lev <- trials[!is.na(trials$chosen_level), ]
bt_levels <- bt_fit(lev$chosen_level, lev$unchosen_level)
bt_by_duration <- lapply(c(`11` = "11", `9` = "9"), function(d) {
  s <- lev[lev$duration == d, ]
  bt_fit(s$chosen_level, s$unchosen_level)
})

out <- list(
  pairs = pair_rows,
  pairs_ci90_first = list(ci_low = ci90[1], ci_high = ci90[2],
                          call = "binom.test(k, n, conf.level = 0.90)"),
  order_bias = list(n = n_all, k = k_first, p = ob$p.value, ci_low = ob$conf.int[1],
                    ci_high = ob$conf.int[2], call = sprintf("binom.test(%d, %d)", k_first, n_all)),
  bt_stimuli = bt_stimuli,
  bt_levels = bt_levels,
  bt_by_duration = bt_by_duration,
  r_version = R.version.string)
writeLines(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE, na = "null"),
           file.path(out_dir, "choice_fixtures.json"))
