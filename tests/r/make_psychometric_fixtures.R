# Reference fits of psychometric functions for tests/analysis/adaptive/test_psychometric.py.
#
# Run from the repository root:   Rscript tests/r/make_psychometric_fixtures.R
# (Debian packages: r-base-core r-cran-jsonlite)
#
# Writes tests/fixtures/analysis/psychometric.json: binomial data (x, k yes of n) and, per
# psychometric function, R's maximum-likelihood threshold and slope with the call that gave
# them. The test suite never needs R.
suppressPackageStartupMessages(library(jsonlite))

set.seed(16)
x <- seq(8, 12, by = 0.5)
n <- rep(12, length(x))
k <- rbinom(length(x), n, plogis((x - 10) * 1.5))

glm_fit <- function(formula, link, data, transform) {
  # a tight convergence criterion: the default (1e-8 in deviance) leaves ~1e-5 in the slope
  fit <- glm(formula, family = binomial(link = link), data = data,
             control = glm.control(epsilon = 1e-14, maxit = 100))
  b <- unname(coef(fit))
  list(threshold = transform(-b[1] / b[2]), slope = b[2],
       log_likelihood = as.numeric(logLik(fit)))
}
d <- data.frame(x = x, k = k, n = n)
ctl <- "control = glm.control(epsilon = 1e-14))"
fits <- list(
  logistic = c(glm_fit(cbind(k, n - k) ~ x, "logit", d, identity),
               call = paste("glm(cbind(k, n - k) ~ x, family = binomial,", ctl)),
  normal = c(glm_fit(cbind(k, n - k) ~ x, "probit", d, identity),
             call = paste('glm(cbind(k, n - k) ~ x, family = binomial(link = "probit"),', ctl)),
  # P = 1 - exp(-exp(b0 + b1 log x)) = 1 - exp(-(x / exp(-b0 / b1))^b1)
  weibull = c(glm_fit(cbind(k, n - k) ~ log(x), "cloglog", d, exp),
              call = paste('glm(cbind(k, n - k) ~ log(x), family = binomial(link = "cloglog"),',
                           ctl))
)

# Fixed guess and lapse: no glm link, so the likelihood is maximised directly.
guess <- 0.5
lapse <- 0.02
k2 <- rbinom(length(x), n, guess + (1 - guess - lapse) * plogis((x - 10) * 1.5))
nll <- function(p) {
  prob <- guess + (1 - guess - lapse) * plogis((x - p[1]) * exp(p[2]))
  -sum(dbinom(k2, n, prob, log = TRUE) - lchoose(n, k2))
}
opt <- optim(c(10, 0), nll, method = "BFGS", control = list(reltol = 1e-15, maxit = 1000))
opt <- optim(opt$par, nll, method = "Nelder-Mead", control = list(reltol = 1e-15, maxit = 5000))
fits$logistic_guess_lapse <- list(
  threshold = opt$par[1], slope = exp(opt$par[2]), log_likelihood = -opt$value,
  guess = guess, lapse = lapse, k = k2,
  call = paste('optim(c(10, 0), nll, method = "BFGS") then Nelder-Mead, nll = -sum(k log P +',
               '(n - k) log(1 - P)), P = 0.5 + 0.48 * plogis((x - t) * exp(log_s))')
)

out <- list(x = x, n = n, k = k, seed = 16, fits = fits)
dir.create("tests/fixtures/analysis", showWarnings = FALSE, recursive = TRUE)
write(toJSON(out, auto_unbox = TRUE, digits = NA, pretty = TRUE),
      "tests/fixtures/analysis/psychometric.json")
