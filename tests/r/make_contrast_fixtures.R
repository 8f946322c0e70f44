# Reference values for tests/analysis/anova/test_planned_contrasts.py: planned contrasts with emmeans'
# contrast(), polynomial ("poly") and custom (a named list of weights), on afex fits with both
# error models, on aov(... + Error(id)) for the pooled error, and on lmer fits (Satterthwaite).
#
# Run from the repository root after tests/r/make_fixtures.R and make_mixed_fixtures.R (it
# reads the CSVs they write):   Rscript tests/r/make_contrast_fixtures.R
# (Debian packages: r-base-core r-cran-afex r-cran-emmeans r-cran-lmertest r-cran-jsonlite)
suppressPackageStartupMessages({
  library(afex)
  library(emmeans)
  library(lmerTest)
  library(jsonlite)
})
emm_options(lmer.df = "satterthwaite")
out_dir <- "tests/fixtures/analysis"

# Factor levels as the Python side orders them (plain byte order for text, numeric order for
# numbers), unless a case gives an order; the fixture records the order used.
set_levels <- function(data, factors, given) {
  for (f in factors) {
    x <- data[[f]]
    lev <- if (!is.null(given[[f]])) given[[f]] else if (is.numeric(x))
      as.character(sort(unique(x))) else sort(unique(as.character(x)), method = "radix")
    data[[f]] <- factor(as.character(x), levels = lev)
  }
  data
}

con_rows <- function(em, method, adjust) {
  cn <- contrast(em, method = method)
  adj <- as.data.frame(summary(cn, adjust = adjust, infer = c(TRUE, TRUE)))
  raw <- as.data.frame(summary(cn, adjust = "none"))
  by <- attr(summary(cn), "by.vars")
  by_label <- if (is.null(by)) NA else
    apply(adj[, by, drop = FALSE], 1, function(r) paste(by, r, sep = "=", collapse = ", "))
  data.frame(contrast = as.character(adj$contrast), by = by_label, estimate = adj$estimate,
             se = adj$SE, df = adj$df, t = adj$t.ratio, p = raw$p.value, p_adj = adj$p.value,
             ci_low = adj$lower.CL, ci_high = adj$upper.CL, stringsAsFactors = FALSE)
}

fits <- list()  # one fit per data set and model
fit_for <- function(d, model) {
  key <- paste(d$name, model)
  if (is.null(fits[[key]])) {
    data <- d$data
    fits[[key]] <<- switch(model,
      multivariate = , univariate = aov_ez(id = d$id, dv = d$dv, data = data,
        within = d$within, between = d$between, fun_aggregate = mean, type = 3,
        include_aov = TRUE),
      # aov(y ~ ... + Error(id)) on the participant x cell means: one pooled within stratum
      pooled = {
        agg <- aggregate(data[[d$dv]], data[c(d$id, d$within, d$between)], mean)
        names(agg)[ncol(agg)] <- "y"
        agg[[d$id]] <- factor(agg[[d$id]])
        f <- as.formula(paste("y ~", paste(c(d$between, d$within), collapse = "*"),
                              "+ Error(", d$id, ")"))
        aov(f, data = agg, contrasts = sapply(c(d$between, d$within),
                                              function(b) "contr.sum", simplify = FALSE))
      },
      mixed = lmer(as.formula(d$formula), data = data, control = lmerControl(
        optimizer = "nloptwrap", optCtrl = list(ftol_abs = 1e-15, ftol_rel = 1e-15,
        xtol_abs = 1e-12, xtol_rel = 1e-12, maxeval = 1e5)),
        contrasts = sapply(c(d$within, d$between), function(b) "contr.sum",
                           simplify = FALSE)))
  }
  fits[[key]]
}

design <- function(name, file, dv, id, within = NULL, between = NULL, levels = list(),
                   formula = NULL) {
  data <- read.csv(file.path(out_dir, file), stringsAsFactors = FALSE)
  data <- set_levels(data, c(within, between), levels)
  list(name = name, file = file, dv = dv, id = id, within = within, between = between,
       formula = formula, data = data,
       levels = lapply(setNames(c(within, between), c(within, between)),
                       function(f) levels(data[[f]])))
}

# spec: the contrast as perceptlab writes it (analysis.contrast_spec), beside its R call
case <- function(d, spec, formula, method, model, adjust) {
  # afex fits: the error model named explicitly (emmeans(..., model = "multivariate"))
  em <- if (model %in% c("multivariate", "univariate"))
    emmeans(fit_for(d, model), as.formula(formula), model = model)
  else emmeans(fit_for(d, model), as.formula(formula))
  list(design = d$name, spec = spec, r_call = paste0("contrast(emmeans(", model, "_fit, ",
       formula, if (model %in% c("multivariate", "univariate")) paste0(", model = \"", model,
       "\"") else "", "), method = ", deparse(method, width.cutoff = 500L)[1], ", adjust = \"",
       adjust, "\")"), model = model, adjust = adjust, rows = con_rows(em, method, adjust))
}

# 1. within only: blink profiles (5 profile x 4 duration x 2 character, 43 participants)
pr <- design("profiles43", "profiles43.csv", "response", "participant",
             within = c("profile", "duration", "character"))
# 2. between and within (unequal n): O'Brien & Kaiser, phase in its time order
ob <- design("obk", "obk.csv", "value", "id", within = c("phase", "hour"),
             between = c("treatment", "gender"), levels = list(phase = c("pre", "post", "fup")))
# 3. a numeric, unequally spaced within factor (doses 1, 2, 4, 8) and a between factor
set.seed(48)
dose <- expand.grid(trial = 1:2, dose = c(1, 2, 4, 8), participant = 1:22)
dose$group <- ifelse(dose$participant <= 10, "g1", "g2")
dose$response <- 10 + 0.6 * log2(dose$dose) - 0.1 * log2(dose$dose)^2 +
  0.3 * (dose$group == "g2") * dose$dose / 8 + rnorm(22, 0, 1)[dose$participant] +
  rnorm(nrow(dose), 0, 0.8)
dose$trial <- NULL
write.csv(dose, file.path(out_dir, "dose22.csv"), row.names = FALSE)
ds <- design("dose22", "dose22.csv", "response", "participant", within = "dose",
             between = "group")
# 4. four within and two between factors (unequal n)
w4 <- design("w4b2", "w4b2.csv", "response", "participant", within = c("A", "B", "C", "D"),
             between = c("grp", "site"))
# 5. the thesis's Ch4 Exp1 shape, pooled error
s61 <- design("smile61", "smile61.csv", "response", "participant", within = c("smile", "head"))
# 6. trial-level mixed models: crossed participants and stimuli, 5 % of trials missing
hol <- design("smile61_holes", "smile61_holes.csv", "response", "participant",
              within = c("smile", "head"),
              formula = "response ~ smile * head + (1 | participant) + (1 | stimulus)")
pu <- design("pingouin_mixed_unbalanced", "pingouin_mixed_unbalanced.csv", "Scores",
             "Subject", within = "Time", between = "Group",
             formula = "Scores ~ Group * Time + (1 | Subject)")

# 7. between factors only: pingouin's data at its first time point (Group 3 levels, unequal n)
pb <- read.csv(file.path(out_dir, "pingouin_mixed_unbalanced.csv"), stringsAsFactors = FALSE)
write.csv(pb[pb$Time == "T0", c("Subject", "Group", "Scores")],
          file.path(out_dir, "pingouin_between.csv"), row.names = FALSE)
pbd <- design("pingouin_between", "pingouin_between.csv", "Scores", "Subject",
              between = "Group")

profile_w <- list("model vs rest" = c(-1, -1, -1, -1, 4), "AL vs SL" = c(1, 0, -1, 0, 0))
cases <- list(
  case(pr, "duration=poly", "~duration", "poly", "multivariate", "none"),
  case(pr, "duration=poly", "~duration", "poly", "univariate", "none"),
  case(pr, "duration=poly2", "~duration", as.list(emmeans:::poly.emmc(1:4, max.degree = 2)),
       "multivariate", "holm"),
  case(pr, "duration|character=poly", "~duration|character", "poly", "multivariate", "holm"),
  case(pr, "profile=model vs rest:-1,-1,-1,-1,4; AL vs SL:1,0,-1,0,0", "~profile",
       profile_w, "multivariate", "bonferroni"),
  case(pr, "profile=model vs rest:-1,-1,-1,-1,4; AL vs SL:1,0,-1,0,0", "~profile",
       profile_w, "univariate", "sidak"),
  case(pr, "profile:duration=model x linear:-3,-3,-3,-3,12,-1,-1,-1,-1,4,1,1,1,1,-4,3,3,3,3,-12",
       "~profile*duration", list("model x linear" = c(-3, -3, -3, -3, 12, -1, -1, -1, -1, 4,
                                                      1, 1, 1, 1, -4, 3, 3, 3, 3, -12)),
       "univariate", "none"),
  case(ob, "treatment=poly", "~treatment", "poly", "multivariate", "none"),
  case(ob, "treatment=control vs treated:-1,-1,2; A vs B:1,-1,0", "~treatment",
       list("control vs treated" = c(-1, -1, 2), "A vs B" = c(1, -1, 0)), "univariate", "holm"),
  case(ob, "phase|treatment=poly", "~phase|treatment", "poly", "multivariate", "bonferroni"),
  case(ob, "phase|treatment=poly", "~phase|treatment", "poly", "univariate", "none"),
  # groups compared at each within level: the between and within strata combined
  case(ob, "treatment|phase=control vs treated:-1,-1,2", "~treatment|phase",
       list("control vs treated" = c(-1, -1, 2)), "univariate", "sidak"),
  case(ob, "treatment|phase=control vs treated:-1,-1,2", "~treatment|phase",
       list("control vs treated" = c(-1, -1, 2)), "multivariate", "none"),
  case(ds, "dose=poly", "~dose", "poly", "multivariate", "none"),
  case(ds, "dose=poly", "~dose", "poly", "univariate", "holm"),
  case(ds, "dose|group=poly2", "~dose|group", as.list(emmeans:::poly.emmc(1:4, max.degree = 2)),
       "univariate", "none"),
  case(ds, "group=g2 - g1:-1,1", "~group", list("g2 - g1" = c(-1, 1)), "multivariate", "none"),
  case(w4, "D|grp=poly", "~D|grp", "poly", "univariate", "bonferroni"),
  case(w4, "grp:D=trend by group:1,-1,0,0,-1,1", "~grp*D",
       list("trend by group" = c(1, -1, 0, 0, -1, 1)), "multivariate", "none"),
  case(s61, "smile=model vs ease:-1,1,0,0; posed vs spont:0,0,1,-1", "~smile",
       list("model vs ease" = c(-1, 1, 0, 0), "posed vs spont" = c(0, 0, 1, -1)), "pooled",
       "holm"),
  case(s61, "smile|head=model vs ease:-1,1,0,0", "~smile|head",
       list("model vs ease" = c(-1, 1, 0, 0)), "pooled", "none"),
  case(hol, "smile=model vs ease:-1,1,0,0; posed vs spont:0,0,1,-1", "~smile",
       list("model vs ease" = c(-1, 1, 0, 0), "posed vs spont" = c(0, 0, 1, -1)), "mixed",
       "bonferroni"),
  case(hol, "smile|head=poly", "~smile|head", "poly", "mixed", "none"),
  case(pbd, "Group=poly", "~Group", "poly", "multivariate", "none"),
  case(pbd, "Group=treated vs control:-2,1,1", "~Group",
       list("treated vs control" = c(-2, 1, 1)), "univariate", "bonferroni"),
  case(pu, "Time=poly", "~Time", "poly", "mixed", "none"),
  case(pu, "Group|Time=poly", "~Group|Time", "poly", "mixed", "sidak")
)
designs <- lapply(list(pr, ob, ds, w4, s61, hol, pu, pbd), function(d)
  list(file = d$file, dv = d$dv, subject = d$id,
       within = I(if (is.null(d$within)) character() else d$within),
       between = I(if (is.null(d$between)) character() else d$between), levels = d$levels,
       random = if (is.null(d$formula)) NULL else d$formula))
names(designs) <- sapply(list(pr, ob, ds, w4, s61, hol, pu, pbd), `[[`, "name")
out <- list(designs = designs, cases = cases,
            source = paste("R", getRversion(), "afex", packageVersion("afex"), "emmeans",
                           packageVersion("emmeans"), "lme4", packageVersion("lme4"),
                           "lmerTest", packageVersion("lmerTest")))
write_json(out, file.path(out_dir, "contrasts.json"), digits = NA, na = "null",
           auto_unbox = TRUE, pretty = TRUE)
