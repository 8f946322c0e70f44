# Reference values for tests/analysis/mixed/test_mixed_model.py: trial-level linear mixed models with
# lme4 + lmerTest (Satterthwaite df, type 3 tests) and emmeans (lmer.df = "satterthwaite").
#
# Run from the repository root after tests/r/make_fixtures.R (it reads the CSVs that writes):
#     Rscript tests/r/make_mixed_fixtures.R
# or, for the near-zero participant variance of tests/analysis/mixed/test_lmm_boundary.py
# alone (writes only mixed_boundary.json, from the committed flat30.csv):
#     Rscript tests/r/make_mixed_fixtures.R boundary
# (Debian packages: r-cran-lmertest r-cran-emmeans r-cran-jsonlite)
suppressPackageStartupMessages({
  library(lmerTest)
  library(emmeans)
  library(jsonlite)
})
options(contrasts = c("contr.sum", "contr.poly"))  # type 3 tests of sum-to-zero coefficients
emm_options(lmer.df = "satterthwaite")
out_dir <- "tests/fixtures/analysis"

fixed_rows <- function(fit) {
  co <- as.data.frame(summary(fit)$coefficients)
  data.frame(term = rownames(co), estimate = co$Estimate, se = co[["Std. Error"]],
             df = co$df, t = co[["t value"]], p = co[["Pr(>|t|)"]], stringsAsFactors = FALSE)
}

anova_rows <- function(fit) {
  a <- as.data.frame(anova(fit, type = 3, ddf = "Satterthwaite"))
  data.frame(effect = rownames(a), df1 = a$NumDF, df2 = a$DenDF, F = a[["F value"]],
             p = a[["Pr(>F)"]], stringsAsFactors = FALSE)
}

variance_rows <- function(fit) {
  vc <- as.data.frame(VarCorr(fit))
  data.frame(group = vc$grp, var1 = ifelse(is.na(vc$var1), "", vc$var1),
             var2 = ifelse(is.na(vc$var2), "", vc$var2), vcov = vc$vcov,
             stringsAsFactors = FALSE)
}

pairs_rows <- function(fit, formula, adjust, spec) {
  pr <- pairs(emmeans(fit, formula), enhance.levels = FALSE)
  adj <- as.data.frame(summary(pr, adjust = adjust, infer = c(TRUE, TRUE)))
  raw <- as.data.frame(summary(pr, adjust = "none"))
  by <- attr(summary(pr), "by.vars")
  by_label <- if (is.null(by)) NA else
    apply(adj[, by, drop = FALSE], 1, function(r) paste(by, r, sep = "=", collapse = ", "))
  data.frame(spec = spec, adjust = adjust, contrast = as.character(adj$contrast),
             by = by_label, estimate = adj$estimate, se = adj$SE, df = adj$df,
             t = adj$t.ratio, p = raw$p.value, p_adj = adj$p.value, ci_low = adj$lower.CL,
             ci_high = adj$upper.CL, stringsAsFactors = FALSE)
}

# The REML surface is flat near its optimum, so lme4's default stopping rule leaves theta
# ~1e-5 from it and Satterthwaite's df (a ratio of derivatives) ~1e-4 off; the reference
# is the optimum itself, reached with tight tolerances.
tight <- lmerControl(optimizer = "nloptwrap",
                     optCtrl = list(ftol_abs = 1e-15, ftol_rel = 1e-15, xtol_abs = 1e-12,
                                    xtol_rel = 1e-12, maxeval = 1e5))

fit_case <- function(name, data, formula, posthoc = list(), reml = TRUE) {
  fit <- lmer(as.formula(formula), data = data, REML = reml, control = tight)
  list(name = name, formula = formula, reml = reml, n = nrow(data),
       anova = anova_rows(fit), fixed = fixed_rows(fit), variance = variance_rows(fit),
       sigma = sigma(fit), logLik = as.numeric(logLik(fit)),
       posthoc = if (length(posthoc)) do.call(rbind, lapply(posthoc, function(p)
         pairs_rows(fit, as.formula(p[[2]]), p[[3]], p[[1]]))) else NULL)
}

# Ratings where participants barely differ (uniform on the scale, 30 participants of the
# smile-model-characters design, 2 x 12 within, 3 characters between): the REML optimum is
# close to, but not on, the participant variance's bound 0
boundary_case <- function() {
  fl <- read.csv(file.path(out_dir, "flat30.csv"),
                 colClasses = c("character", "character", "character", "character", "numeric"))
  fl$participant <- factor(fl$participant)
  fl$character <- factor(fl$character)
  fl$smile_type <- factor(fl$smile_type)
  fl$sample <- factor(fl$sample, levels = as.character(1:12))  # numeric order, as perceptlab's
  case <- fit_case("flat", fl,
                   "response ~ smile_type * sample * character + (1 | participant)")
  fit <- lmer(as.formula(case$formula), data = fl, REML = TRUE, control = tight)
  dev <- as.function(fit)  # the profiled REML criterion of theta, as lme4 minimises it
  # anova(type = 3)'s hypothesis rows carry stray entries up to ~3e-6 on other terms'
  # coefficients (here), enough to move smile_type's small F (0.0061) by 2.5e-4 relative;
  # contest() on the term's own coefficients (rows of the identity) is the same test
  # without them
  b <- fixef(fit)
  term_of <- attr(model.matrix(fit), "assign")
  labels <- attr(terms(fit), "term.labels")
  case$contest <- do.call(rbind, lapply(seq_along(labels), function(i) {
    l <- diag(length(b))[term_of == i, , drop = FALSE]
    ct <- contest(fit, l, joint = TRUE)
    data.frame(effect = labels[i], df1 = ct$NumDF, df2 = ct$DenDF, F = ct[["F value"]],
               p = ct[["Pr(>F)"]], stringsAsFactors = FALSE)
  }))
  case$theta <- getME(fit, "theta")
  case$REMLcrit <- REMLcrit(fit)
  case$REMLcrit_at_theta0 <- dev(0)
  case$source <- paste("R", getRversion(), "lme4", packageVersion("lme4"), "lmerTest",
                       packageVersion("lmerTest"))
  case
}
if (identical(commandArgs(trailingOnly = TRUE), "boundary")) {
  write_json(boundary_case(), file.path(out_dir, "mixed_boundary.json"), digits = NA,
             na = "null", auto_unbox = TRUE, pretty = TRUE)
  quit(save = "no")
}

# Ch4 Exp1 shape with 5 % of the trials missing at random (unequal trials, some missing cells)
sm <- read.csv(file.path(out_dir, "smile61.csv"), stringsAsFactors = TRUE)
set.seed(5)
holes <- sm[-sample(nrow(sm), round(0.05 * nrow(sm))), ]
write.csv(holes, file.path(out_dir, "smile61_holes.csv"), row.names = FALSE)
# pingouin's unbalanced mixed design: a between factor (Group) and a within factor (Time)
pu <- read.csv(file.path(out_dir, "pingouin_mixed_unbalanced.csv"), stringsAsFactors = TRUE)
# Ch3 Exp1 shape: 57 x 16 cells, two clips per cell
lin <- read.csv(file.path(out_dir, "linearity57.csv"), stringsAsFactors = TRUE)

cases <- list(
  fit_case("crossed", holes,
           "response ~ smile * head + (1 | participant) + (1 | stimulus)",
           list(list("smile", "~smile", "tukey"), list("head|smile", "~head|smile", "holm"))),
  fit_case("slope", holes,
           "response ~ smile * head + (1 + head | participant) + (1 | stimulus)",
           list(list("smile", "~smile", "bonferroni"))),
  fit_case("participant_only_ml", holes, "response ~ smile * head + (1 | participant)",
           reml = FALSE),
  fit_case("between", pu, "Scores ~ Group * Time + (1 | Subject)",
           list(list("Group", "~Group", "tukey"), list("Group|Time", "~Group|Time", "none"))),
  fit_case("linearity", lin,
           "response ~ space * time * smile * character + (1 | participant) + (1 | stimulus)")
)
names(cases) <- sapply(cases, `[[`, "name")
cases$source <- paste("R", getRversion(), "lme4", packageVersion("lme4"), "lmerTest",
                      packageVersion("lmerTest"), "emmeans", packageVersion("emmeans"))
write_json(cases, file.path(out_dir, "mixed.json"), digits = NA, na = "null",
           auto_unbox = TRUE, pretty = TRUE)
