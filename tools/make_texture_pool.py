#!/usr/bin/python3
"""Build a facade/ground texture pool for the renderer from photographs in Debian packages.

    /usr/bin/python3 tools/make_texture_pool.py --out /tmp/pool_test

Makes the *test* pool: photographs from Debian 12 packages that ../shared/textures/pool_dev does not
use at all (pool_dev's LICENSES.md lists its packages), so renders made with it show facades that no
setting was tuned on. The pool is not kept in the repository; this script is how it is re-made.

What it does:
  * `apt-get download PKG=VERSION` for each package below into a temporary folder and unpacks it
    with `dpkg -x` (nothing is installed); the versions are pinned, so the same packages give the
    same bytes (for the same OpenCV build: JPEG encoding is OpenCV's). `--debs DIR` uses .deb files
    already in DIR instead of downloading.
  * every source photo is converted to grey, scaled so that its longer side is at most --long-side
    pixels (ground photos: 1024; never up, except to reach one cell), and cut into a centred grid of
    NON-overlapping 512x384 cells (ground photos: 512x512), so two textures never show the same surface.
  * each cell is mildly contrast-normalised (1st..99th percentile stretched towards 16..239, gain
    at most --max-gain), then kept only if it has texture: cv2.ORB_create(500) finds >= --min-keypoints
    keypoints on it and its grey-level standard deviation is >= --min-std (flat sky, bokeh and
    water are dropped).
  * at most --max-per-photo cells per photo, in row-major order; files are numbered in the order
    of SOURCES (facade_NNNN.jpg, ground_NN.jpg), JPEG quality 92, and LICENSES.md lists, per
    photo, package, version, file, author, license and which textures came from it.
--check-against ../shared/textures/pool_dev reports the most similar facade pair across the two
pools (ORB + homography RANSAC; takes minutes): for this pool no pair reaches even 8 ratio-test
matches (reported as 0 inliers), while a rescaled, shifted
copy of a pool_dev facade gives 152.
Enlightenment's backgrounds are Edje files (.edj, an EET archive); the photo is stored in them as
plain JPEG streams at several resolutions, and the largest one that decodes is used.
"""
import argparse, bz2, hashlib, os, pickle, re, shutil, subprocess, sys, tempfile
import numpy as np
import cv2

TW, TH = 512, 384       # facade texture size (renderer's TW, TH)
GS = 512                # ground texture size

E_LIC = 'BSD-2-clause (debian/copyright "Files: *")'
E_AUTH = 'Carsten Haitzler and Enlightenment contributors'
T_LIC = 'GPL-2+ (debian/copyright "Files: *"; AUTHORS.txt: templates)'
T_AUTH = 'Bill Kendrick'
PACKAGES = {            # package: pinned version (Debian 12 "bookworm")
    'enlightenment-data': '0.25.4-2',
    'tuxpaint-data': '1:0.9.28-sdl2-1',
    'lomiri-wallpapers-20.04': '20.04.0-2',
    'digikam-data': '4:7.9.0-1',
    'python3-scipy': '1.10.1-2',
}
_EB = '/usr/share/enlightenment/data/backgrounds/'
_TT = '/usr/share/tuxpaint/templates/'
_SM = '/usr/lib/python3/dist-packages/scipy/misc/'
# (package, file in package, author, license, role); role: facade | ground
SOURCES = [
    ('enlightenment-data', _EB + 'Bamboo.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Foggy-Trees.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'God-Rays.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Green-Maple.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Lichen-Branches.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Mountain.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Peaks.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Red-Maple.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Sea-of-Lanterns.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Snow-Trees.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Spruce-Needles.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Sunset-Clouds.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'White-Flower.edj', E_AUTH, E_LIC, 'facade'),
    ('enlightenment-data', _EB + 'Yellow-Flower.edj', E_AUTH, E_LIC, 'facade'),
    ('lomiri-wallpapers-20.04', '/usr/share/backgrounds/Kleiber_by_Lukas_Baubkus.jpg',
     'Lukas Baubkus 2021', 'CC-BY-SA-3.0', 'facade'),
    ('digikam-data', '/usr/share/digikam/about/images/body-background.jpg',
     'digiKam developers', 'GPL-2+ (debian/copyright, default for the package)', 'facade'),
    ('tuxpaint-data', _TT + 'corn_maze.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'jellyfish.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'lighthouse.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'mossy_bark.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'mossy_log.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'ocean_splash.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'ocean_waves.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'redwoods_above.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'sheep.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'spiders_web.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'sun_behind_clouds.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'sun_behind_leaves.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'trees_above.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'trees_at_dusk.jpg', T_AUTH, T_LIC, 'facade'),
    ('tuxpaint-data', _TT + 'wool_mill_machine.jpg', T_AUTH, T_LIC, 'facade'),
    ('python3-scipy', _SM + 'ascent.dat', 'public-domain-image.com ("accent-to-the-top.jpg")',
     'Public domain (scipy.misc.ascent docstring)', 'facade'),
    ('python3-scipy', _SM + 'face.dat', 'public-domain-image.com ("raccoon-procyon-lotor.jpg")',
     'Public domain (scipy.misc.face docstring)', 'facade'),
    # ground: photos of stone / rock surfaces, used for nothing else
    ('tuxpaint-data', _TT + 'rocks.jpg', T_AUTH, T_LIC, 'ground'),
    ('tuxpaint-data', _TT + 'mudstone.jpg', T_AUTH, T_LIC, 'ground'),
    ('tuxpaint-data', _TT + 'cliff.jpg', T_AUTH, T_LIC, 'ground'),
    ('tuxpaint-data', _TT + 'burnt_bark.jpg', T_AUTH, T_LIC, 'ground'),
]


def fetch(work, debs_dir):
    """download (or find) and unpack every package; returns {package: (root dir, version)}"""
    roots = {}
    for pkg, ver in PACKAGES.items():
        deb = None
        if debs_dir:
            for f in sorted(os.listdir(debs_dir)):
                if f.startswith(pkg + '_') and f.endswith('.deb'):
                    deb = os.path.join(debs_dir, f)
        if deb is None:
            subprocess.run(['apt-get', 'download', '%s=%s' % (pkg, ver)], cwd=work, check=True,
                           stdout=subprocess.DEVNULL)
            deb = [os.path.join(work, f) for f in sorted(os.listdir(work))
                   if f.startswith(pkg + '_') and f.endswith('.deb')][0]
        got = subprocess.run(['dpkg-deb', '-f', deb, 'Version'], check=True, capture_output=True,
                             text=True).stdout.strip()
        if got != ver:
            sys.exit('%s: version %s, expected %s (the pool would not be the same bytes)' % (deb, got, ver))
        root = os.path.join(work, 'x_' + pkg)
        if not os.path.isdir(root):
            subprocess.run(['dpkg', '-x', deb, root], check=True)
        roots[pkg] = (root, ver)
        print('package %s %s' % (pkg, ver), file=sys.stderr)
    return roots


def load_grey(path):
    """grey uint8 image of a source file (JPEG/PNG, Edje archive, scipy .dat)"""
    if path.endswith('.edj'):
        data = open(path, 'rb').read()
        best = None
        for m in re.finditer(b'\xff\xd8\xff', data):          # JPEG start-of-image markers
            im = cv2.imdecode(np.frombuffer(data, np.uint8, offset=m.start()), cv2.IMREAD_GRAYSCALE)
            if im is not None and (best is None or im.size > best.size):
                best = im
        return best
    if path.endswith('ascent.dat'):
        with open(path, 'rb') as f:
            return np.asarray(pickle.load(f)).astype(np.uint8)
    if path.endswith('face.dat'):
        rgb = np.frombuffer(bz2.decompress(open(path, 'rb').read()), np.uint8).reshape(768, 1024, 3)
        return cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)
    return cv2.imread(path, cv2.IMREAD_GRAYSCALE)


def normalise(c, max_gain):
    """mild contrast normalisation: 1st..99th percentile towards 16..239, gain <= max_gain"""
    lo, hi = np.percentile(c, 1), np.percentile(c, 99)
    gain = min(max_gain, 223.0 / max(1.0, hi - lo))
    mid = 0.5 * (lo + hi)
    return np.clip(np.round((c.astype(np.float32) - mid) * gain + 127.5), 0, 255).astype(np.uint8)


def cells(g, cw, ch, long_side):
    """non-overlapping cw x ch crops of g scaled to at most long_side (row-major, centred grid)"""
    h, w = g.shape
    s = min(1.0, long_side / max(w, h))
    s = max(s, cw / w, ch / h)                  # small photos: up just enough for one cell
    if abs(s - 1.0) > 1e-9:
        g = cv2.resize(g, (max(cw, int(round(w * s))), max(ch, int(round(h * s)))),
                       interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_CUBIC)
    h, w = g.shape
    nx, ny = w // cw, h // ch
    x0, y0 = (w - nx * cw) // 2, (h - ny * ch) // 2
    return [g[y0 + j * ch:y0 + (j + 1) * ch, x0 + i * cw:x0 + (i + 1) * cw] for j in range(ny) for i in range(nx)]


def check_against(out, other, orb):
    """largest homography-RANSAC inlier count between any new facade and any facade of `other`
    (a shared photo gives hundreds; unrelated photos a handful)"""
    def feats(d):
        fs = sorted(f for f in os.listdir(d) if f.startswith('facade_') and f.endswith('.jpg'))
        return fs, [orb.detectAndCompute(cv2.imread(os.path.join(d, f), cv2.IMREAD_GRAYSCALE), None) for f in fs]
    fo, ko = feats(other)
    fn, kn = feats(out)
    desc = np.vstack([d for _, d in ko]); owner = np.concatenate([np.full(len(d), i) for i, (_, d) in enumerate(ko)])
    bf = cv2.BFMatcher(cv2.NORM_HAMMING)
    worst = (0, '', '')
    for f, (kp, d) in zip(fn, kn):
        good = [m[0] for m in bf.knnMatch(d, desc, k=2) if len(m) == 2 and m[0].distance < 0.8 * m[1].distance]
        votes = np.bincount(owner[[m.trainIdx for m in good]], minlength=len(fo)) if good else np.zeros(len(fo), int)
        for j in np.argsort(-votes, kind='stable')[:3]:       # only the best-voted candidates get RANSAC
            mj = [m for m in good if owner[m.trainIdx] == j]
            if len(mj) < 8:
                continue
            base = int(np.nonzero(owner == j)[0][0])
            p1 = np.float32([kp[m.queryIdx].pt for m in mj]); p2 = np.float32([ko[j][0][m.trainIdx - base].pt for m in mj])
            _, mask = cv2.findHomography(p1, p2, cv2.RANSAC, 3.0)
            n = int(mask.sum()) if mask is not None else 0
            if n > worst[0]:
                worst = (n, f, fo[j])
    return worst


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--out', default='/tmp/pool_test', help='output folder (created; must be empty or absent)')
    ap.add_argument('--debs', default='', help='folder with the .deb files already downloaded')
    ap.add_argument('--work', default='', help='unpack here (kept) instead of a temporary folder')
    ap.add_argument('--long-side', type=int, default=3840, help='photos are scaled to at most this [px]')
    ap.add_argument('--min-keypoints', type=int, default=250, help='ORB(500) keypoints a kept crop needs')
    ap.add_argument('--min-std', type=float, default=22.0, help='grey-level std. dev. a kept crop needs')
    ap.add_argument('--max-per-photo', type=int, default=28)
    ap.add_argument('--max-gain', type=float, default=3.0, help='largest contrast stretch of a crop')
    ap.add_argument('--check-against', default='', help='another pool (e.g. pool_dev): report the most similar pair')
    a = ap.parse_args()
    if os.path.isdir(a.out) and os.listdir(a.out):
        sys.exit('%s is not empty' % a.out)
    os.makedirs(a.out, exist_ok=True)
    work = a.work or tempfile.mkdtemp(prefix='texpool_')
    os.makedirs(work, exist_ok=True)
    roots = fetch(work, a.debs)
    cv2.setNumThreads(1)
    orb = cv2.ORB_create(500)
    rows = []
    nf = ng = 0
    kps_kept = []
    for pkg, path, author, lic, role in SOURCES:
        root, ver = roots[pkg]
        g = load_grey(root + path)
        if g is None:
            sys.exit('cannot read %s from %s' % (path, pkg))
        cw, ch = (TW, TH) if role == 'facade' else (GS, GS)
        names = []
        for c in cells(g, cw, ch, a.long_side if role == 'facade' else 1024):
            c = normalise(c, a.max_gain)
            k = len(orb.detect(c, None))
            if k < a.min_keypoints or c.std() < a.min_std:
                continue
            if len(names) >= a.max_per_photo:
                break
            if role == 'facade':
                name = 'facade_%04d.jpg' % nf; nf += 1; kps_kept.append(k)
            else:
                name = 'ground_%02d.jpg' % ng; ng += 1
            cv2.imwrite(os.path.join(a.out, name), c, [cv2.IMWRITE_JPEG_QUALITY, 92])
            names.append(name)
        print('%-24s %-50s %dx%d -> %d %s' % (pkg, os.path.basename(path), g.shape[1], g.shape[0], len(names), role),
              file=sys.stderr)
        if names:
            rng = names[0] if len(names) == 1 else '%s .. %s (%d)' % (names[0], names[-1], len(names))
            rows.append('| %d | %s (%s) | %s | %s | %s | %s |' % (len(rows) + 1, pkg, ver, path, author, lic, rng))
    with open(os.path.join(a.out, 'LICENSES.md'), 'w') as f:
        f.write('# pool_test: source photographs and licenses\n\n')
        f.write('Made by `tools/make_texture_pool.py` (loopdetect repository): grayscale crops (resized, mildly\n'
                'contrast-normalised) of the photographs below, taken from Debian 12 binary packages (downloaded\n'
                'with `apt-get download PKG=VERSION`, unpacked with `dpkg -x`, not installed). License = as stated\n'
                'in the package\'s /usr/share/doc/PKG/copyright (and more specific upstream metadata where noted).\n'
                'Crops are derivative works under the same license as their source photo. This pool uses none of\n'
                'the packages that pool_dev uses, so it shares no source photo with pool_dev.\n'
                'Crops of one photo never overlap. Kept crops: cv2.ORB_create(500) finds >= %d keypoints, grey\n'
                'std >= %.0f; photos scaled to a longer side of at most %d px. OpenCV %s.\n\n'
                % (a.min_keypoints, a.min_std, a.long_side, cv2.__version__))
        f.write('%d facade textures, %d ground textures, %d source photos.\n\n' % (nf, ng, len(rows)))
        f.write('| # | package (version) | file in package | copyright / author | license | textures |\n')
        f.write('|---|---|---|---|---|---|\n')
        f.write('\n'.join(rows) + '\n')
    h = hashlib.sha256()
    for fn in sorted(os.listdir(a.out)):
        h.update(fn.encode()); h.update(open(os.path.join(a.out, fn), 'rb').read())
    print('%d facades (ORB keypoints min %d, median %d), %d ground, %d photos -> %s; sha256 of the pool %s'
          % (nf, min(kps_kept), int(np.median(kps_kept)), ng, len(rows), a.out, h.hexdigest()[:16]), file=sys.stderr)
    if not a.work:
        shutil.rmtree(work)
    if a.check_against:
        n, f1, f2 = check_against(a.out, a.check_against, orb)
        print('most similar facade pair across the pools: %s ~ %s/%s, %d homography inliers'
              % (f1, a.check_against, f2, n), file=sys.stderr)


if __name__ == '__main__':
    main()
