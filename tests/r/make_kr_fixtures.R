# Reference values for the Kenward-Roger tests of tests/analysis/mixed/test_kenward_roger.py: pbkrtest's
# KRmodcomp per type 3 term, summary(fit, ddf = "Kenward-Roger") and emmeans with
# lmer.df = "kenward-roger", on the lmer fits of make_mixed_fixtures.R.
#
# Run from the repository root after tests/r/make_mixed_fixtures.R (it reads the CSVs that
# writes):   Rscript tests/r/make_kr_fixtures.R
# (Debian packages: r-cran-lmertest r-cran-pbkrtest r-cran-emmeans r-cran-jsonlite)
suppressPackageStartupMessages({
  library(lmerTest)
  library(pbkrtest)
  library(emmeans)
  library(jsonlite)
})
options(contrasts = c("contr.sum", "contr.poly"))  # type 3 terms of sum-to-zero coefficients
emm_options(lmer.df = "kenward-roger")
out_dir <- "tests/fixtures/analysis"
tight <- lmerControl(optimizer = "nloptwrap",
                     optCtrl = list(ftol_abs = 1e-15, ftol_rel = 1e-15, xtol_abs = 1e-12,
                                    xtol_rel = 1e-12, maxeval = 1e5))

# KRmodcomp(fit, L) with L the rows of one term's coefficients (each term's type 3 test)
kr_rows <- function(fit) {
  assign <- attr(getME(fit, "X"), "assign")
  labels <- attr(terms(fit), "term.labels")
  do.call(rbind, lapply(seq_along(labels), function(i) {
    L <- diag(length(assign))[assign == i, , drop = FALSE]
    s <- KRmodcomp(fit, L)$stats
    data.frame(effect = labels[i], df1 = s$ndf, df2 = s$ddf, F = s$Fstat, p = s$p.value,
               F_unscaled = s$FstatU, F_scaling = s$F.scaling, stringsAsFactors = FALSE)
  }))
}

fixed_rows <- function(fit) {
  co <- as.data.frame(summary(fit, ddf = "Kenward-Roger")$coefficients)
  data.frame(term = rownames(co), estimate = co$Estimate, se = co[["Std. Error"]],
             df = co$df, t = co[["t value"]], p = co[["Pr(>|t|)"]], stringsAsFactors = FALSE)
}

lmertest_rows <- function(fit) {  # lmerTest's own Kenward-Roger F (for comparison only)
  a <- as.data.frame(anova(fit, type = 3, ddf = "Kenward-Roger"))
  data.frame(effect = rownames(a), df2 = a$DenDF, F = a[["F value"]], stringsAsFactors = FALSE)
}

pairs_rows <- function(fit, formula, adjust, spec) {
  pr <- pairs(emmeans(fit, formula), enhance.levels = FALSE)
  adj <- as.data.frame(summary(pr, adjust = adjust, infer = c(TRUE, TRUE)))
  by <- attr(summary(pr), "by.vars")
  by_label <- if (is.null(by)) NA else
    apply(adj[, by, drop = FALSE], 1, function(r) paste(by, r, sep = "=", collapse = ", "))
  data.frame(spec = spec, adjust = adjust, contrast = as.character(adj$contrast),
             by = by_label, estimate = adj$estimate, se = adj$SE, df = adj$df,
             t = adj$t.ratio, p_adj = adj$p.value, stringsAsFactors = FALSE)
}

# contrast(emmeans(fit, formula), method, adjust); spec: as perceptlab writes the contrast
contrast_rows <- function(fit, spec, formula, method, adjust) {
  cn <- contrast(emmeans(fit, as.formula(formula)), method = method)
  adj <- as.data.frame(summary(cn, adjust = adjust, infer = c(TRUE, TRUE)))
  by <- attr(summary(cn), "by.vars")
  by_label <- if (is.null(by)) NA else
    apply(adj[, by, drop = FALSE], 1, function(r) paste(by, r, sep = "=", collapse = ", "))
  data.frame(spec = spec, adjust = adjust, contrast = as.character(adj$contrast),
             by = by_label, estimate = adj$estimate, se = adj$SE, df = adj$df,
             t = adj$t.ratio, p_adj = adj$p.value, ci_low = adj$lower.CL,
             ci_high = adj$upper.CL, stringsAsFactors = FALSE)
}

kr_case <- function(name, data, formula, posthoc = list(), contrasts = list()) {
  fit <- lmer(as.formula(formula), data = data, REML = TRUE, control = tight)
  list(name = name, formula = formula, n = nrow(data), kr = kr_rows(fit),
       fixed = fixed_rows(fit), lmertest = lmertest_rows(fit),
       contrasts = if (length(contrasts)) do.call(rbind, lapply(contrasts, function(c)
         do.call(contrast_rows, c(list(fit), c)))) else NULL,
       posthoc = if (length(posthoc)) do.call(rbind, lapply(posthoc, function(p)
         pairs_rows(fit, as.formula(p[[2]]), p[[3]], p[[1]]))) else NULL)
}

holes <- read.csv(file.path(out_dir, "smile61_holes.csv"), stringsAsFactors = TRUE)
pu <- read.csv(file.path(out_dir, "pingouin_mixed_unbalanced.csv"), stringsAsFactors = TRUE)
pu$Subject <- factor(pu$Subject)
cases <- list(
  kr_case("crossed", holes, "response ~ smile * head + (1 | participant) + (1 | stimulus)",
          list(list("smile", "~smile", "tukey"), list("head|smile", "~head|smile", "none")),
          list(list("smile=model vs ease:-1,1,0,0; posed vs spont:0,0,1,-1", "~smile",
                    list("model vs ease" = c(-1, 1, 0, 0), "posed vs spont" = c(0, 0, 1, -1)),
                    "holm"),
               list("smile|head=poly", "~smile|head", "poly", "none"))),
  kr_case("slope", holes,
          "response ~ smile * head + (1 + head | participant) + (1 | stimulus)"),
  kr_case("between", pu, "Scores ~ Group * Time + (1 | Subject)",
          list(list("Group", "~Group", "bonferroni")),
          list(list("Time|Group=poly2", "~Time|Group",
                    as.list(emmeans:::poly.emmc(1:4, max.degree = 2)), "sidak")))
)
names(cases) <- sapply(cases, `[[`, "name")
cases$source <- paste("R", getRversion(), "lme4", packageVersion("lme4"), "pbkrtest",
                      packageVersion("pbkrtest"), "lmerTest", packageVersion("lmerTest"),
                      "emmeans", packageVersion("emmeans"))
write_json(cases, file.path(out_dir, "kenward_roger.json"), digits = NA, na = "null",
           auto_unbox = TRUE, pretty = TRUE)
