"""Trial-level linear mixed models (lme4's REML fit, Satterthwaite and Kenward-Roger df)."""
