"""Optional cross-check (not needed by the tests): is the Mitsuba one-bounce reference biased
by Mitsuba 3's `ldsampler`?

Renders assets/bunny/bunny_on_plane.gltf under assets/envmaps/courtyard.exr with Mitsuba 3
(`pip install mitsuba==3.9.1`, variant scalar_rgb) at 64x64, depth 2 and 3, with the
`independent` and the `ldsampler` sampler, and prints for each (and for mc-render renders given
on the command line) the masked mean of the one-bounce light (depth 3 - depth 2) and the
4x4-block (16x16 at 256^2) rel RMSE, against the box-reduced reference and against Mitsuba's
`independent` render.

    python3 mitsuba_sampler_bias.py [OURS_D2.exr OURS_D3.exr]

with OURS_D*.exr from `mc-render ... --width 64 --height 64 --max-depth D --spp 4096`.
About 5 minutes on 2 cores.
"""
import json, sys
from pathlib import Path
import numpy as np
import mitsuba as mi

mi.set_variant('scalar_rgb')
ASSETS = Path(__file__).resolve().parents[3] / 'assets'
RES = 64


def gltf_meshes():
    path = ASSETS / 'bunny/bunny_on_plane.gltf'
    g = json.loads(path.read_text())
    buf = (path.parent / g['buffers'][0]['uri']).read_bytes()

    def accessor(i):
        a = g['accessors'][i]
        view = g['bufferViews'][a['bufferView']]
        n = {'SCALAR': 1, 'VEC3': 3}[a['type']]
        dtype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16}[a['componentType']]
        data = np.frombuffer(buf, dtype, a['count'] * n, view.get('byteOffset', 0) + a.get('byteOffset', 0))
        return data.reshape(a['count'], n)

    for m in g['meshes']:
        p = m['primitives'][0]
        yield (m['name'], accessor(p['attributes']['POSITION']), accessor(p['attributes']['NORMAL']),
               accessor(p['indices']).astype(np.uint32))
    camera = next(n for n in g['nodes'] if 'camera' in n)
    yield camera, g['cameras'][0]['perspective']


def mesh(name, positions, normals, faces):
    m = mi.Mesh(name, len(positions), len(faces) // 3, has_vertex_normals=True)
    params = mi.traverse(m)
    params['vertex_positions'] = type(params['vertex_positions'])(positions.ravel())
    params['vertex_normals'] = type(params['vertex_positions'])(normals.ravel())
    params['faces'] = type(params['faces'])(faces.ravel())
    params.update()
    m.set_bsdf(mi.load_dict({'type': 'diffuse', 'reflectance': {'type': 'rgb', 'value': 0.8}}))
    return m


def rotate(q, v):
    u, w = np.array(q[:3]), q[3]
    return 2 * u.dot(v) * u + (w * w - u.dot(u)) * np.array(v) + 2 * w * np.cross(u, v)


def environment():
    """courtyard.exr resampled for Mitsuba's envmap (column x at u = x/W, row y at v = y/(H-1))
    from relume's bilinear lookup (texel centres at ((x+0.5)/W, (y+0.5)/H), see assets/README.md),
    at twice the resolution so that Mitsuba's own bilinear lookup stays close to it."""
    img = np.array(mi.Bitmap(str(ASSETS / 'envmaps/courtyard.exr')))[..., :3].astype(np.float64)
    h, w, _ = img.shape
    u, v = np.meshgrid(np.arange(2 * w) / (2 * w), np.arange(2 * h + 1) / (2 * h))
    px, py = u * w - 0.5, np.clip(v * h - 0.5, 0, h - 1)
    x0 = np.floor(px).astype(int)
    fx = (px - x0)[..., None]
    y0 = np.minimum(py.astype(int), h - 1)
    fy = (py - y0)[..., None]
    x0, x1, y1 = x0 % w, (x0 + 1) % w, np.minimum(y0 + 1, h - 1)
    top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
    bottom = img[y1, x0] * (1 - fx) + img[y1, x1] * fx
    return mi.Bitmap((top * (1 - fy) + bottom * fy).astype(np.float32))


def render(depth, sampler, spp, seeds):
    *meshes, (camera, persp) = gltf_meshes()
    origin = np.array(camera['translation'], float)
    forward, up = rotate(camera['rotation'], [0, 0, -1]), rotate(camera['rotation'], [0, 1, 0])
    scene = {
        'type': 'scene',
        'integrator': {'type': 'path', 'max_depth': depth},
        'sensor': {
            'type': 'perspective', 'fov': float(np.degrees(persp['yfov'])), 'fov_axis': 'y',
            'to_world': mi.ScalarTransform4f().look_at(origin=origin.tolist(), target=(origin + forward).tolist(), up=up.tolist()),
            'film': {'type': 'hdrfilm', 'width': RES, 'height': RES, 'rfilter': {'type': 'box'}, 'pixel_format': 'rgb'},
            'sampler': {'type': sampler, 'sample_count': spp},
        },
        'env': {'type': 'envmap', 'bitmap': environment()},
    }
    scene.update({name: mesh(name, p, n, f) for name, p, n, f in meshes})
    scene = mi.load_dict(scene)
    return np.mean([np.array(mi.render(scene, seed=s))[..., :3] for s in seeds], axis=0)


def read(path, reduce=1):
    img = np.array(mi.Bitmap(str(path)))[..., :3].astype(np.float64)
    h, w, c = img.shape
    return img.reshape(h // reduce, reduce, w // reduce, reduce, c).mean((1, 3))


def main():
    f = 256 // RES
    mask256 = read(ASSETS / 'refs/bunny_mask.exr')[..., 0] > 0.5
    mask = mask256.reshape(RES, f, RES, f).all((1, 3))
    images = {'mitsuba_ref (ldsampler)': (read(ASSETS / 'refs/bunny_courtyard_direct.exr', f),
                                          read(ASSETS / 'refs/bunny_courtyard_onebounce.exr', f))}
    images['mitsuba independent 8192'] = tuple(render(d, 'independent', 4096, [1, 2]) for d in (2, 3))
    images['mitsuba ldsampler 64 x 64 seeds'] = tuple(render(d, 'ldsampler', 64, range(64)) for d in (2, 3))
    images['mitsuba ldsampler 4096'] = tuple(render(d, 'ldsampler', 4096, [3]) for d in (2, 3))
    if len(sys.argv) == 3:
        images['mc-render'] = (read(sys.argv[1]), read(sys.argv[2]))

    def blocks(img):
        sums = (img * mask[..., None]).reshape(RES // 4, 4, RES // 4, 4, 3).sum((1, 3))
        counts = mask.reshape(RES // 4, 4, RES // 4, 4).sum((1, 3))
        keep = counts >= 8
        return sums[keep] / counts[keep][:, None]

    for base_name in ['mitsuba_ref (ldsampler)', 'mitsuba independent 8192']:
        b2, b3 = images[base_name]
        print(f'against {base_name}:')
        for name, (d2, d3) in images.items():
            if name == base_name:
                continue
            light = (d3[mask].mean() - d2[mask].mean()) / (b3[mask].mean() - b2[mask].mean())
            rmse = [np.sqrt(((blocks(o) - blocks(r)) ** 2).mean()) / blocks(r).mean() for o, r in ((d2, b2), (d3, b3))]
            print(f'  {name:32s} one-bounce light {light:.4f}; block rel RMSE depth 2 {rmse[0]:.4f}, depth 3 {rmse[1]:.4f}')


if __name__ == '__main__':
    main()
