"""The body of a rating design's `analysis.R` (`bundle_r.py` writes its settings above it).

The R code follows the reference scripts of the test suite (tests/r/make_fixtures.R,
make_mixed_fixtures.R, make_kr_fixtures.R): afex's `aov_ez` with car's univariate and
multivariate tables, emmeans on the afex fit (model = "multivariate" or "univariate"), the
pooled error as `aov(y ~ ... + Error(participant))` on the participant x cell means, and
`lmerTest::lmer` with `anova(type = 3)` (pbkrtest for Kenward-Roger). It reads only the
bundle's files and prints one `NUMBER<TAB>key<TAB>value` line per number of the report, keyed
as `analysis/numbers.tsv` (perceptlab's own numbers) is.
"""

from __future__ import annotations

RATINGS_R = r"""
# ---- the data: the kept responses, as the report analyses them -------------------------
d <- read.csv(file.path(ROOT, RESPONSES), colClasses = "character", na.strings = "")
left_out <- read.csv(file.path(ROOT, EXCLUSIONS), colClasses = "character")$participant
d <- d[!(d$participant %in% left_out) & d$practice != "true" & d$catch != "true", ]
d$y <- as.numeric(d[[DV]])
d <- d[!is.na(d$y), ]  # rows without a rating are left out before averaging
for (f in c(WITHIN, BETWEEN)) d[[f]] <- factor(d[[f]], levels = if (is.null(LEVELS[[f]]))
  sort(unique(d[[f]])) else LEVELS[[f]])
d$participant <- factor(d$participant)
FACTORS <- c(BETWEEN, WITHIN)
sum_contrasts <- sapply(FACTORS, function(f) "contr.sum", simplify = FALSE)

# participant x cell means: trials averaged per participant and cell
cell_means <- aggregate(d$y, d[c("participant", FACTORS)], mean)
names(cell_means)[ncol(cell_means)] <- "y"
complete <- table(cell_means$participant) == prod(sapply(WITHIN, function(f) nlevels(d[[f]])))
cells <- droplevels(cell_means[cell_means$participant %in% names(complete)[complete], ])

# ---- the report's numbers ---------------------------------------------------------------
emit <- function(key, value) {
  text <- if (is.null(value) || length(value) == 0 || is.na(value) || !is.finite(value)) "NA"
          else sprintf("%.17g", as.numeric(value))
  cat("NUMBER\t", paste(key, collapse = "/"), "\t", text, "\n", sep = "")
}
emit_row <- function(prefix, row, stats) for (s in stats) emit(c(prefix, s), row[[s]])

# ---- descriptives: each effect's cell and marginal means (Cousineau-Morey SEs) ----------
effects_of <- function(factors) unlist(lapply(seq_along(factors), function(k)
  combn(factors, k, FUN = function(x) paste(x, collapse = ":"), simplify = FALSE)), FALSE)
descriptives <- function(effect) {
  fs <- strsplit(effect, ":")[[1]]
  wf <- WITHIN[WITHIN %in% fs]; bf <- BETWEEN[BETWEEN %in% fs]
  marg <- aggregate(cells$y, cells[c("participant", BETWEEN, wf)], mean)  # each one's marginal
  names(marg)[ncol(marg)] <- "z"
  # Cousineau's normalisation within the participant's group of the effect's between factors
  group <- if (length(bf)) interaction(marg[bf], drop = TRUE) else factor(rep(1, nrow(marg)))
  marg$subj_mean <- ave(marg$z, marg$participant)
  subj <- unique(data.frame(participant = marg$participant, m = marg$subj_mean, g = group))
  gmean <- tapply(subj$m, subj$g, mean)
  marg$norm <- marg$z - marg$subj_mean + gmean[as.character(group)]
  j <- if (length(wf)) prod(sapply(wf, function(f) nlevels(cells[[f]]))) else 1
  morey <- if (j > 1) sqrt(j / (j - 1)) else NA
  keys <- marg[c(bf, wf)]
  split_by <- if (length(c(bf, wf))) interaction(keys, drop = TRUE, lex.order = TRUE) else factor(1)
  # emmeans' marginal mean: the other between factors' groups weighted equally
  grp_means <- aggregate(marg$z, marg[c(BETWEEN, wf)], mean)
  names(grp_means)[ncol(grp_means)] <- "gm"
  emm <- aggregate(grp_means$gm, grp_means[c(bf, wf)], mean)
  names(emm)[ncol(emm)] <- "emm"
  for (lev in levels(split_by)) {
    rows <- marg[split_by == lev, ]
    n <- nrow(rows); crit <- if (n > 1) qt(0.975, n - 1) else NA
    sd_ <- if (n > 1) sd(rows$z) else NA
    sd_cm <- if (n > 1) sd(rows$norm) * morey else NA
    first <- sapply(c(bf, wf), function(f) as.character(rows[[f]][1]))
    label <- paste(paste0(c(bf, wf), "=", first),
                   collapse = ",")
    hit <- Reduce(`&`, lapply(c(bf, wf), function(f) as.character(emm[[f]]) == first[[f]]),
                  rep(TRUE, nrow(emm)))
    key <- c("descriptives", effect, label)
    emit(c(key, "n"), n); emit(c(key, "mean"), mean(rows$z)); emit(c(key, "sd"), sd_)
    emit(c(key, "se"), sd_ / sqrt(n)); emit(c(key, "se_cm"), sd_cm / sqrt(n))
    emit(c(key, "ci"), crit * sd_ / sqrt(n)); emit(c(key, "ci_cm"), crit * sd_cm / sqrt(n))
    emit(c(key, "emm"), emm$emm[hit])
  }
}

# ---- post hocs and planned contrasts (emmeans), one family per `by` group ---------------
# afex names within levels as R names ("AL-ease" becomes "AL.ease"): labels get theirs back
ORIGINAL <- unlist(unname(lapply(LEVELS, function(l) setNames(l, make.names(l)))))
original <- function(label) {
  tokens <- strsplit(label, " ", fixed = TRUE)[[1]]
  mapped <- ifelse(tokens %in% names(ORIGINAL) & tokens != "-", ORIGINAL[tokens], tokens)
  paste(mapped, collapse = " ")
}
pairs_emit <- function(table_name, effect, em, adjust, pairs_fun) {
  pr <- pairs_fun(em)
  adj <- as.data.frame(summary(pr, adjust = adjust, infer = c(TRUE, TRUE)))
  raw <- as.data.frame(summary(pr, adjust = "none", infer = c(FALSE, TRUE)))
  by <- attr(summary(pr), "by.vars")
  for (i in seq_len(nrow(adj))) {
    levels_by <- sapply(by, function(b) original(as.character(adj[i, b])))
    label <- if (is.null(by)) "-" else paste(by, levels_by, sep = "=", collapse = ", ")
    key <- c(table_name, effect, label, original(as.character(adj$contrast[i])))
    emit(c(key, "estimate"), adj$estimate[i]); emit(c(key, "se"), adj$SE[i])
    emit(c(key, "df"), adj$df[i]); emit(c(key, "t"), adj$t.ratio[i])
    emit(c(key, "p"), raw$p.value[i]); emit(c(key, "p_adj"), adj$p.value[i])
    emit(c(key, "ci_low"), adj$lower.CL[i]); emit(c(key, "ci_high"), adj$upper.CL[i])
  }
}
posthocs <- function(emm_of) {
  for (effect in POSTHOC) {
    fs <- strsplit(effect, ":")[[1]]
    targets <- if (length(fs) < 2 || identical(SIMPLE, FALSE)) character(0)
               else if (isTRUE(SIMPLE)) fs else intersect(SIMPLE, fs)
    if (!length(targets)) {
      em <- emm_of(as.formula(paste("~", paste(fs, collapse = "*"))))
      pairs_emit("posthoc", effect, em, ADJUST, function(e) pairs(e, enhance.levels = FALSE))
    }
    for (t in targets) {
      em <- emm_of(as.formula(paste("~", t, "|", paste(setdiff(fs, t), collapse = "*"))))
      pairs_emit("posthoc", t, em, ADJUST, function(e) pairs(e, enhance.levels = FALSE))
    }
  }
  for (spec in CONTRASTS) {
    rhs <- paste(spec$effect, collapse = "*")
    if (length(spec$by)) rhs <- paste(rhs, "|", paste(spec$by, collapse = "*"))
    em <- emm_of(as.formula(paste("~", rhs)))
    method <- if (length(spec$weights)) spec$weights else "poly"
    extra <- if (!length(spec$weights) && !is.null(spec$degree)) list(max.degree = spec$degree)
             else list()
    pairs_emit("contrasts", paste(spec$effect, collapse = ":"), em, CONTRAST_ADJUST,
               function(e) do.call(contrast, c(list(e, method = method), extra)))
  }
}

# ---- the tests ----------------------------------------------------------------------------
emit("n_participants", if (MODEL == "mixed") nlevels(droplevels(d$participant))
                       else nlevels(cells$participant))
if (MODEL == "mixed") {
  suppressPackageStartupMessages(library(lmerTest))
  random <- paste(sapply(RANDOM, function(r) paste0("(", if (grepl("\\|", r)) {
    parts <- trimws(strsplit(r, "\\|")[[1]])
    paste0("1 + ", sub("^1\\s*\\+\\s*", "", parts[1]), " | ", parts[2])
  } else paste0("1 | ", r), ")")), collapse = " + ")
  for (r in RANDOM) { g <- trimws(sub(".*\\|", "", r)); d[[g]] <- factor(d[[g]]) }
  # the within factors first: the effects are named as perceptlab's mixed model names them
  formula <- as.formula(paste("y ~", paste(c(WITHIN, BETWEEN), collapse = " * "), "+", random))
  fit <- lmer(formula, data = d, REML = TRUE, contrasts = sum_contrasts,
              control = lmerControl(optimizer = "bobyqa", optCtrl = list(maxfun = 1e5)))
  ddf <- if (DDF == "kenward-roger") "Kenward-Roger" else "Satterthwaite"
  tab <- as.data.frame(anova(fit, type = 3, ddf = ddf))
  for (effect in rownames(tab)) {
    emit(c("anova", effect, "df1"), tab[effect, "NumDF"])
    emit(c("anova", effect, "df2"), tab[effect, "DenDF"])
    emit(c("anova", effect, "F"), tab[effect, "F value"])
    emit(c("anova", effect, "p"), tab[effect, "Pr(>F)"])
  }
  emit("n_trials", nobs(fit))
  vc <- as.data.frame(VarCorr(fit))
  for (i in seq_len(nrow(vc))) {
    names_of <- sapply(c(vc$var1[i], vc$var2[i]), function(v) if (is.na(v)) "-" else v)
    emit(c("variance", vc$grp[i], names_of, "vcov"), vc$vcov[i])
  }
  emm_options(lmer.df = DDF, pbkrtest.limit = 1e6, lmerTest.limit = 1e6)
  posthocs(function(f) emmeans(fit, f))
} else {
  fit <- aov_ez(id = "participant", dv = "y", data = cells, within = if (length(WITHIN)) WITHIN,
                between = if (length(BETWEEN)) BETWEEN, observed = if (length(OBSERVED)) OBSERVED,
                type = 3, include_aov = MODEL == "univariate" || ERROR == "pooled",
                anova_table = list(correction = "none", es = c("ges", "pes")))
  nice <- fit$anova_table
  stats <- c("df1", "df2", "mse", "F", "p", "ges", "pes", "eps_gg", "eps_hf", "p_gg", "p_hf")
  rows <- list()
  if (length(WITHIN)) {
    s <- summary(fit$Anova, multivariate = TRUE)
    uni <- as.data.frame(unclass(s$univariate.tests))
    uni <- uni[rownames(uni) != "(Intercept)", ]
    adjusted <- s$pval.adjustments
    for (effect in rownames(uni)) {
      row <- list(df1 = uni[effect, "num Df"], df2 = uni[effect, "den Df"],
                  mse = uni[effect, "Error SS"] / uni[effect, "den Df"], F = uni[effect, "F value"],
                  p = uni[effect, "Pr(>F)"], ges = nice[effect, "ges"], pes = nice[effect, "pes"],
                  ss = uni[effect, "Sum Sq"], eps_gg = NA, eps_hf = NA, p_gg = NA, p_hf = NA)
      corrected <- !is.null(adjusted) && effect %in% rownames(adjusted)
      if (any(strsplit(effect, ":")[[1]] %in% WITHIN) && !corrected) {
        # one within contrast: car gives no correction, its epsilon is 1 (as perceptlab says)
        row$eps_gg <- 1; row$eps_hf <- 1; row$p_gg <- row$p; row$p_hf <- row$p
      }
      if (corrected) {
        row$eps_gg <- adjusted[effect, "GG eps"]; row$p_gg <- adjusted[effect, "Pr(>F[GG])"]
        row$eps_hf <- adjusted[effect, "HF eps"]; row$p_hf <- adjusted[effect, "Pr(>F[HF])"]
      }
      rows[[effect]] <- row
    }
    sph <- s$sphericity.tests
    if (!is.null(sph) && nrow(sph) > 0) for (effect in rownames(sph)) {
      emit(c("sphericity", effect, "W"), sph[effect, "Test statistic"])
      emit(c("sphericity", effect, "p"), sph[effect, "p-value"])
    }
    tests <- list(Pillai = stats:::Pillai, Wilks = stats:::Wilks, "Hotelling-Lawley" = stats:::HL,
                  Roy = stats:::Roy)
    for (effect in names(s$multivariate.tests)) {
      if (!any(strsplit(effect, ":")[[1]] %in% WITHIN)) next
      h <- s$multivariate.tests[[effect]]
      # fewer residual df than within contrasts: a singular error matrix, no test (NA)
      eig <- tryCatch(Re(eigen(qr.coef(qr(h$SSPE), h$SSPH), symmetric = FALSE)$values),
                      error = function(e) NULL)
      for (t in names(tests)) {
        v <- if (is.null(eig)) rep(NA, 4) else tests[[t]](eig, h$df, h$df.residual)
        key <- c("multivariate", effect, t)
        emit(c(key, "statistic"), v[1]); emit(c(key, "F"), v[2]); emit(c(key, "df1"), v[3])
        emit(c(key, "df2"), v[4]); emit(c(key, "p"), pf(v[2], v[3], v[4], lower.tail = FALSE))
      }
    }
  } else {  # between factors only: afex's table is the whole ANOVA
    for (effect in rownames(nice)) rows[[effect]] <- list(df1 = nice[effect, "num Df"],
      df2 = nice[effect, "den Df"], mse = nice[effect, "MSE"], F = nice[effect, "F"],
      p = nice[effect, "Pr(>F)"], ges = nice[effect, "ges"], pes = nice[effect, "pes"])
  }
  if (ERROR == "pooled") {
    # every within effect against one error: aov(y ~ ... + Error(participant)) on the cell means
    pooled <- paste("y ~", paste(FACTORS, collapse = "*"), "+ Error(participant)")
    pooled_fit <- aov(as.formula(pooled), data = cells, contrasts = sum_contrasts)
    for (stratum in summary(pooled_fit)) {
      tab <- as.data.frame(stratum[[1]]); rownames(tab) <- gsub(" ", "", rownames(tab))
      if (!"Residuals" %in% rownames(tab)) next
      res <- tab["Residuals", ]
      for (effect in setdiff(rownames(tab), "Residuals")) {
        if (!any(strsplit(effect, ":")[[1]] %in% WITHIN)) next
        row <- rows[[effect]]
        row$df2 <- res$Df; row$mse <- res[["Sum Sq"]] / res$Df; row$F <- tab[effect, "F value"]
        row$p <- tab[effect, "Pr(>F)"]
        row$pes <- tab[effect, "Sum Sq"] / (tab[effect, "Sum Sq"] + res[["Sum Sq"]])
        row$eps_gg <- NA; row$eps_hf <- NA; row$p_gg <- NA; row$p_hf <- NA
        rows[[effect]] <- row
      }
    }
    emm_of <- function(f) emmeans(pooled_fit, f)
  } else {
    emm_of <- function(f) emmeans(fit, f, model = MODEL)
  }
  for (effect in names(rows)) emit_row(c("anova", effect), rows[[effect]], stats)
  posthocs(emm_of)
}
for (effect in effects_of(FACTORS)) descriptives(effect)
"""
