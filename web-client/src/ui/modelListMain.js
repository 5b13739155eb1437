import { ModelList } from './ModelList.js';

new ModelList(document.querySelector('main')).load();
