// Runs a Flamenco job type's compileJob() with the parts of the Manager's scripting API it uses
// (author.Task, author.Command, frameChunker), and prints the compiled tasks as JSON.
// usage: node flamenco_harness.js JOB_TYPE.js SETTINGS_JSON
const fs = require("fs");
const vm = require("vm");

function frameList(spec) {
    const frames = [];
    for (const part of spec.split(",").map((p) => p.trim()).filter((p) => p)) {
        const m = part.match(/^(-?\d+)\s*(?:-|\.\.)\s*(-?\d+)$/);
        if (m) {
            for (let f = Number(m[1]); f <= Number(m[2]); f++) frames.push(f);
        } else {
            frames.push(Number(part));
        }
    }
    return frames;
}

// Flamenco's frameChunker: consecutive frames in chunks of `size`, each written as "a-b" or "a".
function frameChunker(spec, size) {
    const frames = frameList(spec);
    const chunks = [];
    for (let i = 0; i < frames.length; i += size) {
        const chunk = frames.slice(i, i + size);
        const runs = [];
        let start = chunk[0], prev = chunk[0];
        for (const f of chunk.slice(1).concat([null])) {
            if (f !== null && f === prev + 1) { prev = f; continue; }
            runs.push(start === prev ? `${start}` : `${start}-${prev}`);
            start = prev = f;
        }
        chunks.push(runs.join(","));
    }
    return chunks;
}

const tasks = [];
const author = {
    Task(name, type) {
        const task = { name, type, commands: [], dependencies: [] };
        task.addCommand = (c) => task.commands.push(c);
        task.addDependency = (t) => task.dependencies.push(t.name);
        return task;
    },
    Command(type, parameters) { return { type, parameters }; },
};
const job = { settings: JSON.parse(process.argv[3]), addTask: (t) => tasks.push(t) };
const context = { author, frameChunker, print: console.log, job };
vm.createContext(context);
vm.runInContext(fs.readFileSync(process.argv[2], "utf8") + "\n;compileJob(job);", context);
console.log(JSON.stringify(tasks.map(({ name, type, commands, dependencies }) => ({ name, type, commands, dependencies }))));
