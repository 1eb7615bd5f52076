#!/usr/bin/env python3
"""Cross-check of the weights' exponential (msp_estimate::weights::weight_exp, the lanes of
soa::exp_lanes_n): the crate's operations replayed in Python floats (IEEE double, the same
order), against a 120-bit mpmath reference on 220 005 points of [-37, 0] (the normalised
log-weights). Prints how far each form is from the exact value and how many results are 0, 1
or 2 ulp from the correctly rounded one, for Estrin's scheme (the crate's since 2026-12-24)
and Horner's (before). Needs mpmath (`pip install mpmath`); outside the Rust build and CI.
"""
import math, struct, random
MAGIC=6755399441055744.0
LN2_HI=6.93145751953125e-1
LN2_LO=1.4286068203094173e-6
LOG2E=math.log2(math.e)
C=[1.0,1.0,0.5,1/6,1/24,1/120,1/720,1/5040,1/40320,1/362880,1/3628800,1/39916800,1/479001600,1/6227020800]
def bits(x): return struct.unpack('<Q',struct.pack('<d',x))[0]
def frombits(b): return struct.unpack('<d',struct.pack('<Q',b & (2**64-1)))[0]
def common(d):
    t=d*LOG2E+MAGIC
    k=t-MAGIC
    r=(d-k*LN2_HI)-k*LN2_LO
    kb=(bits(t)-bits(MAGIC)) & (2**64-1)
    scale=frombits(((kb+1023)*(1<<52)))
    return r,scale
def estrin(d):
    r,scale=common(d)
    r2=r*r; r4=r2*r2; r8=r4*r4
    q=[C[2*m]+C[2*m+1]*r for m in range(7)]
    s0=q[0]+q[1]*r2; s1=q[2]+q[3]*r2; s2=q[4]+q[5]*r2
    t0=s0+s1*r4; t1=s2+q[6]*r4
    return (t0+t1*r8)*scale
def horner(d):
    r,scale=common(d)
    inv=[1/6227020800,1/479001600,1/39916800,1/3628800,1/362880,1/40320,1/5040,1/720,1/120,1/24,1/6,0.5]
    p=inv[0]
    for c in inv[1:]: p=p*r+c
    p=p*r+1.0; p=p*r+1.0
    return p*scale
try:
    import mpmath; mpmath.mp.prec=120
    def ref(d): return mpmath.exp(mpmath.mpf(d))
except ImportError:
    ref=None
random.seed(1)
xs=[0.0,-0.0,-37.0,-1e-300,-5e-324]+[-random.random()*37 for _ in range(200000)]+[-random.random()*1e-3 for _ in range(20000)]
worst_e=worst_h=0; diff=0
for x in xs:
    e=estrin(x); h=horner(x)
    if e!=h: diff+=1
    if ref:
        R=ref(x); ulp=math.ulp(float(R))
        worst_e=max(worst_e, float(abs(mpmath.mpf(e)-R)/ulp))
        worst_h=max(worst_h, float(abs(mpmath.mpf(h)-R)/ulp))
    else:
        R=math.exp(x); ulp=math.ulp(R)
        worst_e=max(worst_e, abs(e-R)/ulp); worst_h=max(worst_h, abs(h-R)/ulp)
print("exp(0)",estrin(0.0), estrin(-0.0), "differ from horner:",diff,"of",len(xs))
print("worst ulp estrin",worst_e,"horner",worst_h, "ref", "mpmath" if ref else "libm")
import collections
def ord_(x): return bits(x)
cnt=collections.Counter(); worst=None
for x in xs:
    e=estrin(x); cr=float(ref(x))
    dist=abs(ord_(e)-ord_(cr))
    cnt[dist]+=1
    if dist>=2 and worst is None: worst=(x,e,cr)
print(cnt, worst)
