#!/usr/bin/env python3
"""tools/calerr-truth.py RUN_DIR OUT_DIR: the true camera of a run with
calibration error drawn (hil-camera --calib-error), as the files
hil-calibrate renders with: OUT_DIR/true_camera.ini (config/camera/camera.ini
with the drawn true intrinsics) and OUT_DIR/true_frames.ini (config/frames.ini
with the true hand-eye mount T_EC D_C). From RUN_DIR/manifest.ini's
[calibration_error]. The mockup's drawn placement (D_M) is not written: no
procedure here calibrates it. docs/CAMERA.md, "The calibration applied".
Run from the repository root."""
import math, re, sys
if len(sys.argv) != 3 or sys.argv[1] in ('-h', '--help'):
    print(__doc__)
    sys.exit(0 if len(sys.argv) == 2 and sys.argv[1] in ('-h', '--help') else 2)
man=sys.argv[1].rstrip('/')+'/manifest.ini'; out=sys.argv[2]
vals={}
import os
os.makedirs(out, exist_ok=True)
sec=None
for line in open(man):
    line=line.strip()
    if line.startswith('['): sec=line[1:-1]; continue
    if sec=='calibration_error' and '=' in line:
        k,v=line.split('=',1); vals[k.strip()]=[float(x) for x in v.split(';')] if ';' in v else v.strip()
if "intrinsics_true" not in vals:
    sys.exit("calerr-truth: " + man + ": no [calibration_error] intrinsics_true (a run without --calib-error?)")
K=vals["intrinsics_true"]
cam=open('config/camera/camera.ini').read()
for key,v in zip(['fx','fy','cx','cy','k1','k2','p1','p2'],K):
    cam=re.sub(r'(?m)^%s = .*$'%key, '%s = %.17g'%(key,v), cam, count=1)
open(out+'/true_camera.ini','w').write(cam)
def qmul(a,b):
    w1,x1,y1,z1=a; w2,x2,y2,z2=b
    return (w1*w2-x1*x2-y1*y2-z1*z2, w1*x2+x1*w2+y1*z2-z1*y2, w1*y2-x1*z2+y1*w2+z1*x2, w1*z2+x1*y2-y1*x2+z1*w2)
def qexp(v):
    a=math.sqrt(sum(x*x for x in v))
    if a<1e-300: return (1,0,0,0)
    s=math.sin(a/2)/a; return (math.cos(a/2),v[0]*s,v[1]*s,v[2]*s)
def qrot(q,v):
    p=(0,)+tuple(v); qc=(q[0],-q[1],-q[2],-q[3])
    r=qmul(qmul(q,p),qc); return r[1:]
fr=open('config/frames.ini').read()
p=[float(x) for x in re.search(r'(?m)^p_EC = (.*)$',fr).group(1).split(';')]
q=[float(x) for x in re.search(r'(?m)^q_EC = (.*)$',fr).group(1).split(';')]
dp=vals['hand_eye_dp_C_m']; dphi=vals['hand_eye_dphi_C_rad']
# T_EC_true = T_EC * D_C,  D_C = (exp(dphi), dp)
pt=[a+b for a,b in zip(p,qrot(q,dp))]
qt=qmul(q,qexp(dphi)); n=math.sqrt(sum(x*x for x in qt)); qt=[x/n for x in qt]
fr=re.sub(r'(?m)^p_EC = .*$','p_EC = %s'%'; '.join('%.17g'%x for x in pt),fr,count=1)
fr=re.sub(r'(?m)^q_EC = .*$','q_EC = %s'%'; '.join('%.17g'%x for x in qt),fr,count=1)
open(out+'/true_frames.ini','w').write(fr)
if 'intrinsics_true' not in str(vals.keys()):
    pass
print('true intrinsics', K)
print('true p_EC', pt, 'q_EC', qt)
