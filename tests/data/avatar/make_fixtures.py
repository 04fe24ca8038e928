#!/usr/bin/env python3
"""Writes the avatar importer's test fixtures (small .gltf files with embedded buffers, and broken
copies of a sample .vrm). Run from the repository root: python3 tests/data/avatar/make_fixtures.py"""
import base64, json, math, os, struct

HERE = os.path.dirname(os.path.abspath(__file__))
SAMPLE = os.path.join(HERE, '..', '..', '..', 'samples', 'data', 'avatars', 'VRMAddon_skinned_min_vrm0.vrm')

# canonical key -> (parent key, rest translation relative to parent, metres; T-pose, faces +Z)
SKELETON = [
    ('hips', None, (0, 1.0, 0)), ('spine', 'hips', (0, 0.1, 0)), ('chest', 'spine', (0, 0.15, 0)),
    ('neck', 'chest', (0, 0.25, 0)), ('head', 'neck', (0, 0.1, 0)),
    ('lsh', 'chest', (0.05, 0.2, 0)), ('lua', 'lsh', (0.12, 0, 0)), ('lla', 'lua', (0.28, 0, 0)), ('lh', 'lla', (0.25, 0, 0)),
    ('rsh', 'chest', (-0.05, 0.2, 0)), ('rua', 'rsh', (-0.12, 0, 0)), ('rla', 'rua', (-0.28, 0, 0)), ('rh', 'rla', (-0.25, 0, 0)),
    ('lul', 'hips', (0.1, -0.05, 0)), ('lll', 'lul', (0, -0.42, 0)), ('lf', 'lll', (0, -0.42, 0)),
    ('rul', 'hips', (-0.1, -0.05, 0)), ('rll', 'rul', (0, -0.42, 0)), ('rf', 'rll', (0, -0.42, 0)),
]
NAMINGS = {
    'mixamo': dict(hips='mixamorig:Hips', spine='mixamorig:Spine', chest='mixamorig:Spine1', neck='mixamorig:Neck',
                   head='mixamorig:Head', lsh='mixamorig:LeftShoulder', lua='mixamorig:LeftArm', lla='mixamorig:LeftForeArm',
                   lh='mixamorig:LeftHand', rsh='mixamorig:RightShoulder', rua='mixamorig:RightArm',
                   rla='mixamorig:RightForeArm', rh='mixamorig:RightHand', lul='mixamorig:LeftUpLeg',
                   lll='mixamorig:LeftLeg', lf='mixamorig:LeftFoot', rul='mixamorig:RightUpLeg', rll='mixamorig:RightLeg',
                   rf='mixamorig:RightFoot'),
    'blender': dict(hips='hips', spine='spine', chest='chest', neck='neck', head='head', lsh='shoulder.L',
                    lua='upper_arm.L', lla='forearm.L', lh='hand.L', rsh='shoulder.R', rua='upper_arm.R',
                    rla='forearm.R', rh='hand.R', lul='thigh.L', lll='shin.L', lf='foot.L', rul='thigh.R',
                    rll='shin.R', rf='foot.R'),
    'cmu': dict(hips='Hips', spine='LowerBack', chest='Spine', neck='Neck', head='Head', lsh='LeftShoulder',
                lua='LeftArm', lla='LeftForeArm', lh='LeftHand', rsh='RightShoulder', rua='RightArm',
                rla='RightForeArm', rh='RightHand', lul='LeftUpLeg', lll='LeftLeg', lf='LeftFoot', rul='RightUpLeg',
                rll='RightLeg', rf='RightFoot'),
    'unnamed': {k: 'bone%02d' % i for i, (k, _, _) in enumerate(SKELETON)},
}


def gltf(names, skin=True, ibm_nan=False, orphan_joints=False):
    keys = [k for k, _, _ in SKELETON]
    world = {}
    for k, p, t in SKELETON:
        world[k] = tuple((world[p][i] if p else 0) + t[i] for i in range(3))
    nodes = []
    for k, p, t in SKELETON:
        children = [keys.index(c) for c, pp, _ in SKELETON if pp == k]
        n = {'name': names[k], 'translation': list(t)}
        if children: n['children'] = children
        nodes.append(n)
    mesh_node = len(nodes)
    nodes.append({'name': 'Body', 'mesh': 0, **({'skin': 0} if skin else {})})
    positions = struct.pack('<9f', 0, 1, 0, 0.1, 1, 0, 0, 1.1, 0)
    indices = struct.pack('<3H', 0, 1, 2) + b'\0\0'
    joints = struct.pack('<12H', *([0, 0, 0, 0] * 3))
    weights = struct.pack('<12f', *([1, 0, 0, 0] * 3))
    ibm = b''
    for k in keys:
        w = world[k]
        m = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -w[0], -w[1], -w[2], 1]
        if ibm_nan and k == 'lla': m[13] = math.nan
        ibm += struct.pack('<16f', *m)
    blob = positions + indices + (joints + weights + ibm if skin else b'')
    views = [dict(buffer=0, byteOffset=0, byteLength=36), dict(buffer=0, byteOffset=36, byteLength=6)]
    accessors = [dict(bufferView=0, componentType=5126, count=3, type='VEC3', min=[0, 1, 0], max=[0.1, 1.1, 0]),
                 dict(bufferView=1, componentType=5123, count=3, type='SCALAR')]
    attributes = {'POSITION': 0}
    if skin:
        views += [dict(buffer=0, byteOffset=44, byteLength=24), dict(buffer=0, byteOffset=68, byteLength=48),
                  dict(buffer=0, byteOffset=116, byteLength=len(ibm))]
        accessors += [dict(bufferView=2, componentType=5123, count=3, type='VEC4'),
                      dict(bufferView=3, componentType=5126, count=3, type='VEC4'),
                      dict(bufferView=4, componentType=5126, count=len(keys), type='MAT4')]
        attributes.update(JOINTS_0=2, WEIGHTS_0=3)
    doc = {
        'asset': {'version': '2.0', 'generator': 'comocap tests/data/avatar/make_fixtures.py'},
        'scene': 0, 'scenes': [{'nodes': [0, mesh_node]}], 'nodes': nodes,
        'meshes': [{'name': 'Body', 'primitives': [{'attributes': attributes, 'indices': 1}]}],
        'buffers': [{'byteLength': len(blob), 'uri': 'data:application/octet-stream;base64,' +
                     base64.b64encode(blob).decode()}],
        'bufferViews': views, 'accessors': accessors,
    }
    if skin:
        doc['skins'] = [{'joints': list(range(len(keys))), 'inverseBindMatrices': 4}]
    if orphan_joints:
        # Two extra joints, parented to each other, that no scene root reaches.
        base = len(nodes)
        doc['nodes'] += [{'name': 'orphan_a', 'children': [base + 1]}, {'name': 'orphan_b'}]
        doc['skins'][0]['joints'] += [base, base + 1]
        doc['accessors'][4]['count'] += 2
        extra = b''.join(struct.pack('<16f', 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1) for _ in range(2))
        blob += extra
        views[4]['byteLength'] += len(extra)
        doc['buffers'][0] = {'byteLength': len(blob), 'uri': 'data:application/octet-stream;base64,' +
                             base64.b64encode(blob).decode()}
    return json.dumps(doc, indent=1, allow_nan=True).replace('NaN', 'NaN')


def write(name, text):
    with open(os.path.join(HERE, name), 'w') as f:
        f.write(text)


for naming in ('mixamo', 'blender', 'cmu', 'unnamed'):
    write('%s_skeleton.gltf' % naming, gltf(NAMINGS[naming]))
write('no_skin.gltf', gltf(NAMINGS['unnamed'], skin=False))
write('joints_not_in_scene.gltf', gltf(NAMINGS['mixamo'], orphan_joints=True))
# JSON has no NaN: put the NaN in the binary buffer (see gltf(ibm_nan=True)).
write('nan_inverse_bind.gltf', gltf(NAMINGS['mixamo'], ibm_nan=True))
write('bone_map_missing_node.json', json.dumps({'humanoid': {'hips': 'pelvis', 'leftHand': 'no_such_hand'}}, indent=1))
write('bone_map_unnamed.json', json.dumps({'humanoid': {
    'hips': 'bone00', 'spine': 'bone01', 'chest': 'bone02', 'neck': 'bone03', 'head': 'bone04',
    'leftShoulder': 'bone05', 'leftUpperArm': 'bone06', 'leftLowerArm': 'bone07', 'leftHand': 'bone08',
    'rightShoulder': 'bone09', 'rightUpperArm': 'bone10', 'rightLowerArm': 'bone11', 'rightHand': 'bone12',
    'leftUpperLeg': 'bone13', 'leftLowerLeg': 'bone14', 'leftFoot': 'bone15',
    'rightUpperLeg': 'bone16', 'rightLowerLeg': 'bone17', 'rightFoot': 'bone18'}}, indent=1))
sample = open(SAMPLE, 'rb').read()
with open(os.path.join(HERE, 'truncated.glb'), 'wb') as f:
    f.write(sample[:len(sample) // 2])
corrupt = bytearray(sample)
corrupt[40:72] = b'\xff' * 32  # inside the JSON chunk
with open(os.path.join(HERE, 'corrupt.glb'), 'wb') as f:
    f.write(bytes(corrupt))
