options(digits=17)
p <- function(name, v) cat(name, "=", formatC(v, digits=17, format="g"), "\n")
mw <- function(name, x, y) { t <- suppressWarnings(wilcox.test(x, y, exact=NULL, correct=TRUE)); p(paste0(name,".W"), t$statistic); p(paste0(name,".p"), t$p.value) }
mw("a", c(1.1, 2.5, 3.7), c(4.2, 5.0, 0.3, 6.1))
mw("b", c(5), c(1, 2))
mw("c", c(1, 2, 2, 3), c(2, 3, 3, 4, 5))
mw("d", c(3.1,4.7,1.2,8.8,6.5,2.2,9.9,7.3), c(10.5,11.2,5.5,12.8,13.1,14.4,6.6,15.0,16.2,17.7,18.1,4.1))
mw("e", c(2,2), c(2,2,2))
mw("f", c(1,1), c(1,2,2))
mw("g", c(7), c(7,8))
set.seed(1); x <- round(rnorm(60, 10, 2), 1); y <- round(rnorm(55, 11, 2), 1)
cat("gx =", paste(x, collapse=", "), "\n"); cat("gy =", paste(y, collapse=", "), "\n")
mw("h", x, y)
mw("i", c(1,2,3,4,5,6,7,8,9,10), c(11,12,13,14,15,16,17,18,19,20))
kw <- function(name, g) { t <- suppressWarnings(kruskal.test(g)); p(paste0(name,".H"), t$statistic); p(paste0(name,".p"), t$p.value) }
kw("k1", list(c(2.9, 3.0, 2.5, 2.6, 3.2), c(3.8, 2.7, 4.0, 2.4), c(2.8, 3.4, 3.7, 2.2, 2.0)))
kw("k2", list(c(1,2,2), c(2,3), c(3,3,4)))
kw("k3", list(c(5), c(1,2), c(7,8,9)))
kw("k4", list(c(1,1), c(1,1,1), c(1)))
# Dunn by the formula (no dunn package in Debian): groups k2
dunn <- function(name, g) { v <- unlist(g); n <- sapply(g, length); N <- length(v); r <- rank(v); grp <- rep(seq_along(g), n)
  mr <- tapply(r, grp, mean); t <- table(v); ts <- sum(t^3 - t); var <- N*(N+1)/12 - ts/(12*(N-1))
  ps <- c(); for (a in 1:(length(g)-1)) for (b in (a+1):length(g)) { z <- (mr[a]-mr[b])/sqrt(var*(1/n[a]+1/n[b])); p(paste0(name,".z",a,b), z); pp <- 2*pnorm(-abs(z)); p(paste0(name,".p",a,b), pp); ps <- c(ps, pp) }
  p(paste0(name,".holm"), p.adjust(ps, "holm")) }
dunn("d1", list(c(2.9, 3.0, 2.5, 2.6, 3.2), c(3.8, 2.7, 4.0, 2.4), c(2.8, 3.4, 3.7, 2.2, 2.0)))
dunn("d2", list(c(1,2,2), c(2,3), c(3,3,4)))
p("holm", p.adjust(c(0.01, 0.04, 0.03, 0.005, 0.5), "holm"))
p("q7", quantile(c(7, 1, 3, 10, 4, 4), c(0.25, 0.5, 0.75), type=7))
p("q7b", quantile(c(2.5), c(0.25, 0.5, 0.75), type=7))
p("q7c", quantile(c(1, 9), c(0.25, 0.5, 0.75), type=7))
p("sd", sd(c(7, 1, 3, 10, 4, 4)))
p("chisq", c(pchisq(5.99, 2, lower.tail=FALSE), pchisq(0.3, 1, lower.tail=FALSE), pchisq(40, 3, lower.tail=FALSE), pchisq(7.5, 5, lower.tail=FALSE), pchisq(100, 4, lower.tail=FALSE)))
library(psych)
m <- matrix(c(4,5,4,2,5,
              3,4,3,3,4,
              5,5,4,1,5,
              2,3,2,4,3,
              4,4,5,2,4,
              3,3,3,3,2,
              NA,4,4,2,5,
              5,4,5,1,4), ncol=5, byrow=TRUE)
a <- psych::alpha(m[complete.cases(m),], keys=c(1,1,1,-1,1), check.keys=FALSE)
p("alpha", a$total$raw_alpha)
a2 <- psych::alpha(m[complete.cases(m),c(1,2,3,5)], check.keys=FALSE)
p("alpha_noreverse", a2$total$raw_alpha)
