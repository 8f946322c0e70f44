"""The body of a choice design's `analysis.R` (`bundle_r.py` writes its settings above it).

As tests/r/make_choice_fixtures.R and make_psychometric_fixtures.R compute them: the exact
binomial test (`binom.test`, Clopper-Pearson interval) of the order bias and of each fixed pair,
`p.adjust` over the pairs, and per participant and group (and pooled) the maximum-likelihood
psychometric function: a binomial `glm` (logit, probit, or cloglog on log x for the Weibull)
when guess and lapse are 0, `optim` on the likelihood otherwise. The report's bootstrap
intervals and Bradley-Terry scale values are not recomputed (README.md says why).
"""

from __future__ import annotations

CHOICE_R = r"""
# ---- the data: the kept choice trials ------------------------------------------------------
d <- read.csv(file.path(ROOT, RESPONSES), colClasses = "character", na.strings = "")
left_out <- read.csv(file.path(ROOT, EXCLUSIONS), colClasses = "character")$participant
d <- d[!(d$participant %in% left_out) & d$practice != "true" & d$catch != "true", ]
d <- d[d$trial_type == "choice", ]
filled <- function(v) !is.na(v) & v != ""
adaptive <- d[filled(d$procedure), ]
pairs <- d[!filled(d$procedure) & filled(d$chosen) & filled(d$unchosen), ]

emit <- function(key, value) {
  text <- if (is.null(value) || length(value) == 0 || is.na(value) || !is.finite(value)) "NA"
          else sprintf("%.17g", as.numeric(value))
  cat("NUMBER\t", paste(key, collapse = "/"), "\t", text, "\n", sep = "")
}
binomial_emit <- function(key, k, n) {
  test <- binom.test(k, n, 0.5, conf.level = CI)
  emit(c(key, "n"), n); emit(c(key, "k"), k); emit(c(key, "proportion"), k / n)
  emit(c(key, "p"), test$p.value)
  emit(c(key, "ci_low"), test$conf.int[1]); emit(c(key, "ci_high"), test$conf.int[2])
  test$p.value
}

# ---- order bias: the alternative shown first chosen, over every choice trial --------------
shown <- rbind(pairs, adaptive)
if (nrow(shown) && any(filled(shown$response))) {
  r <- as.numeric(shown$response[filled(shown$response)])
  binomial_emit("order", sum(r == 1), length(r))
}

# ---- fixed pairs: how often alternative a (the first in byte order) was chosen ------------
if (nrow(pairs)) {
  named <- if ("stimulus" %in% names(pairs)) filled(pairs$stimulus) else rep(FALSE, nrow(pairs))
  ends <- t(apply(pairs[c("chosen", "unchosen")], 1, function(x) sort(x, method = "radix")))
  pairs$a <- ends[, 1]; pairs$b <- ends[, 2]
  pairs$pair <- ifelse(named, pairs$stimulus, paste(pairs$a, "vs", pairs$b))
  ps <- c(); keys <- list()
  for (name in sort(unique(pairs$pair), method = "radix")) {
    rows <- pairs[pairs$pair == name, ]
    a <- sort(unique(c(rows$chosen, rows$unchosen)), method = "radix")[1]
    keys[[name]] <- c("pairs", name)
    ps[name] <- binomial_emit(keys[[name]], sum(rows$chosen == a), nrow(rows))
  }
  adjusted <- if (PAIR_ADJUST == "sidak") 1 - (1 - ps)^length(ps) else p.adjust(ps, PAIR_ADJUST)
  for (name in names(ps)) emit(c(keys[[name]], "p_adj"), adjusted[name])
}

# ---- adaptive procedures: the psychometric function per participant and group -------------
fit_function <- function(x, yes) {
  k <- tapply(yes, x, sum); n <- tapply(yes, x, length); u <- as.numeric(names(k))
  counts <- data.frame(u = u, k = as.vector(k), n = as.vector(n))
  if (GUESS == 0 && LAPSE == 0) {
    link <- c(logistic = "logit", normal = "probit", weibull = "cloglog")[[FUNCTION]]
    if (FUNCTION == "weibull") counts$u <- log(counts$u)
    # a tight convergence criterion: the default (1e-8 in deviance) leaves ~1e-5 in the slope
    fit <- suppressWarnings(glm(cbind(k, n - k) ~ u, family = binomial(link = link), data = counts,
                                control = glm.control(epsilon = 1e-14, maxit = 100)))
    b <- unname(coef(fit))
    location <- -b[1] / b[2]
    return(c(threshold = if (FUNCTION == "weibull") exp(location) else location, slope = b[2]))
  }
  cdf <- switch(FUNCTION, logistic = plogis, normal = pnorm, weibull = function(z) 1 - exp(-exp(z)))
  if (FUNCTION == "weibull") counts$u <- log(counts$u)
  nll <- function(p) {
    prob <- GUESS + (1 - GUESS - LAPSE) * cdf((counts$u - p[1]) * exp(p[2]))
    -sum(dbinom(counts$k, counts$n, prob, log = TRUE))
  }
  start <- c(mean(counts$u), 0)
  opt <- optim(start, nll, method = "BFGS", control = list(reltol = 1e-15, maxit = 1000))
  opt <- optim(opt$par, nll, method = "Nelder-Mead", control = list(reltol = 1e-15, maxit = 5000))
  c(threshold = if (FUNCTION == "weibull") exp(opt$par[1]) else opt$par[1], slope = exp(opt$par[2]))
}
if (nrow(adaptive)) {
  adaptive$x <- as.numeric(adaptive$x); adaptive$yes <- as.numeric(adaptive$yes)
  adaptive <- adaptive[!is.na(adaptive$x) & !is.na(adaptive$yes), ]
  unit <- if (is.null(GROUP)) adaptive$procedure else
    do.call(paste, c(lapply(strsplit(GROUP, ":")[[1]], function(f) adaptive[[f]]), sep = ":"))
  for (level in sort(unique(unit), method = "radix")) {
    cell <- adaptive[unit == level, ]
    people <- unique(cell$participant)
    for (who in c(people[order(as.numeric(people))], "pooled")) {
      own <- if (who == "pooled") cell else cell[cell$participant == who, ]
      key <- c("thresholds", who, level)
      emit(c(key, "n_trials"), nrow(own))
      estimate <- tryCatch(fit_function(own$x, own$yes),
                           error = function(e) c(threshold = NA, slope = NA))
      emit(c(key, "threshold"), estimate[["threshold"]]); emit(c(key, "slope"), estimate[["slope"]])
    }
  }
}
"""
